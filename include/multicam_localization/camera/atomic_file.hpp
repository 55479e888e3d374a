// Forwarding header: the atomic file writer lives in io/atomic_file.hpp (mcl::io). Kept while code
// in other branches still includes it from here; remove once nothing does.
#pragma once

#include "multicam_localization/io/atomic_file.hpp"

namespace mcl::camera {
using io::write_file_atomically;
}  // namespace mcl::camera
