// Cooperative stop: the host turns SIGINT/SIGTERM into a stop request; long calls (training,
// recording) poll StopRequested() and return early, leaving their files consistent.
#pragma once

namespace mimic {

// True once a stop was requested (Ctrl-C, SIGTERM, or RequestStop()). Cheap: one atomic load.
bool StopRequested();
// Ask every long-running loop to stop at its next check. Async-signal-safe.
void RequestStop();
// Forget an earlier request (tests, or a host that runs several pipelines).
void ClearStopRequest();

}  // namespace mimic
