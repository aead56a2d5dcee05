// nirtrack's markers and tool poses as OpenIGTLink (v2) messages, the way 3D
// Slicer (OpenIGTLinkIF) and PLUS expect them. Plain library: no DDS, no
// sockets. Each message is returned packed (header + body, CRC set), ready to
// be written to any number of connections.
//
//   TRANSFORM "Marker<id>To<Reference>"   one per marker measured in 3D in this
//                                          frame: identity rotation, the marker's
//                                          position (mm) as translation
//   TRANSFORM "<Tool>To<Reference>"        one per valid tool pose
//   POINT     "<points_device>"            every marker measured in 3D, one
//                                          element each (name "Marker<id>",
//                                          group "NIRF", radius 1.25 mm)
// Reference: "NIRCam" for the NIR camera frame (the default), or the tracker's
// base frame (e.g. "world" -> "World") with `frame: base`. The message time
// stamp is the time the positions are for: the exposure stamp of the NIR frame
// (acquisition time), or with the tracker's track.predict_to_publish the time
// it predicted them to (MarkerArray.predicted_stamp_ns, ToolPoseArray's stamp).
// Markers that are only predicted (OCCLUDED, LOST, no measured 3D) are not
// sent: a receiver keeps the last transform it got, which is what Slicer shows.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nirtrack/msg/all.h"

namespace nirtrack::igtl_bridge {

struct BridgeOptions {
    std::string frame = "nir";                // "nir": position_nir_mm; "base": position_base_mm (when valid)
    std::string camera_reference = "NIRCam";  // the reference name for the NIR frame
    std::string points_device = "NIRMarkers";  // POINT message device name; empty: no POINT message
    bool tools = true;                         // TRANSFORMs of the tool poses
};

struct Encoded {
    std::string type;  // "TRANSFORM", "POINT"
    std::string device;
    std::string bytes;  // the packed message
};

// "world" -> "World"; names are limited to 20 bytes by the protocol: longer
// ones are cut (and the caller told by the returned name).
std::string reference_name(const std::string& frame);
std::string device_name(const std::string& name);

std::vector<Encoded> encode_markers(const msg::MarkerArray& markers, const BridgeOptions& options);
std::vector<Encoded> encode_tools(const msg::ToolPoseArray& tools, const BridgeOptions& options);

}  // namespace nirtrack::igtl_bridge
