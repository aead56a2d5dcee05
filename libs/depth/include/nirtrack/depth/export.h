// `nirtrack-depth export`: depth of a raw plenoptic frame stored as a file,
// written as a point cloud (PCD or PLY, PCL) and optionally the total-focus
// image; the frame may also come from an MCAP recording (nirtrack-record). No DDS.
#pragma once

namespace nirtrack::depth {

// argv[0] is "export". Returns the process exit code (0 ok, 1 failure,
// 2 usage error).
int run_export(int argc, char** argv);

}  // namespace nirtrack::depth
