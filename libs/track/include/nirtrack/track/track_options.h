// The options of nirtrack-track, each declared beside its field: the
// service's topics and files (track.*) and the pipeline's (PipelineOptions:
// track.*, blob.*, tracker.*, fusion.*, depth.*, tools.*, requests.*).
// `nirtrack-track --print-config` prints them with their documentation.
#pragma once

#include <string>
#include <vector>

#include "nirtrack/common/cli.h"
#include "nirtrack/common/config.h"
#include "nirtrack/common/result.h"
#include "nirtrack/track/pipeline.h"

namespace nirtrack::track {

struct TrackOptions {
    PipelineOptions pipeline;
    std::string image_topic = "nir/image";
    std::string depth_topic = "plenoptic/depth";
    std::vector<std::string> calibration_files;
    std::string tool_file;
    bool calibration_topics = true;

    void declare(ConfigSchema& s);
    Status validate() const;
    // The command line's shortcuts for keys (--mode, --init, --tools).
    static void add_arguments(ArgParser& args, std::vector<std::string>& assignments);
};

}  // namespace nirtrack::track
