// Camera: a source of frames (a webcam, a video file, a rendered simulation, a synthetic human).
#pragma once

#include <cstdint>
#include <string>

#include "mimic/component.h"
#include "mimic/status.h"
#include "mimic/types.h"

namespace mimic {

struct CameraInfo {
  int width = 0;   // px of the frames Grab() returns
  int height = 0;  // px
  double fps = 30.0;
  bool live = false;  // true for a device that keeps running whether or not it is read
};

// Lifecycle: constructed -> Reset(seed) -> Grab()* -> (Reset -> Grab*)* -> destroyed.
// Set-up calls (constructor, Reset) throw mimic::Error; Grab() runs in the control loop and
// returns a Status instead: kEndOfStream at the end of a finite source, kTimeout when a device is
// late, kError when it is gone.
class Camera : public Component {
 public:
  static constexpr Interface kInterface = Interface::kCamera;
  ~Camera() override;

  virtual CameraInfo Info() const = 0;
  // Restart the stream: files rewind to their first frame, synthetic sources reseed.
  virtual void Reset(uint64_t seed) = 0;
  // Control loop: the next frame into `out` (its image may be reused between calls).
  virtual Status Grab(Frame& out) = 0;
};

}  // namespace mimic
