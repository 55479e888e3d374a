// Client options for loopback tests: short timeouts and backoff, so failures show within seconds.
#pragma once

#include "multicam_localization/ingest/stream_client.hpp"

#include <string>

inline mcl::ingest::StreamClientOptions fast_client_options(const std::string& url) {
  mcl::ingest::StreamClientOptions o;
  o.url = url;
  o.connect_timeout_s = 1.0;
  o.stall_timeout_s = 1.0;
  o.reconnect_initial_s = 0.05;
  o.reconnect_max_s = 0.2;
  return o;
}
