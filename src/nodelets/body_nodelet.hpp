// Runs a node's body as a nodelet. The body is one class, constructed in onInit from the nodelet's
// handles (its topics on `nh`, its parameters and services on `pnh`) and owned until unload. A body
// refuses its configuration by throwing from the constructor: the FATAL here says why (nodelet's
// loader reports only that loading failed), and the standalone node (src/nodes/) then exits 1.
#pragma once

#include <nodelet/nodelet.h>

#include <exception>
#include <memory>

namespace mcl::nodelets {

enum class Callbacks {
  kSerialized,  // one at a time, as under ros::spin() (the nodelet's single-threaded queue)
  kConcurrent,  // on the manager's worker threads (a slow service must not hold back the images)
};

template <class Body, Callbacks kCallbacks = Callbacks::kSerialized>
class BodyNodelet : public nodelet::Nodelet {
 private:
  void onInit() final {
    constexpr bool concurrent = kCallbacks == Callbacks::kConcurrent;
    ros::NodeHandle& nh = concurrent ? getMTNodeHandle() : getNodeHandle();
    ros::NodeHandle& pnh = concurrent ? getMTPrivateNodeHandle() : getPrivateNodeHandle();
    try {
      body_ = std::make_unique<Body>(nh, pnh);
    } catch (const std::exception& e) {
      NODELET_FATAL("%s: %s", getName().c_str(), e.what());
      throw;
    }
  }

  std::unique_ptr<Body> body_;
};

}  // namespace mcl::nodelets
