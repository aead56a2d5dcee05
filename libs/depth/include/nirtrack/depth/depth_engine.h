// Virtual depth of one raw frame with the chosen backend: the prepared image
// (CPU), the per-lens kernel on the CPU threads or on the GPU, then the
// estimate filter (CPU). What the service, the export tool and the benchmark
// share. Plain library, no DDS.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "nirtrack/depth/pixel_noise.h"
#include "nirtrack/depth/virtual_depth.h"

namespace nirtrack::depth {

namespace cuda {
class Matcher;
}

class DepthEngine {
public:
    // backend: "cpu", "cuda" (falls back to the CPU with a note when this
    // build or machine has no CUDA) or "auto" (CUDA when available).
    DepthEngine(const MatchParams& p, int threads, const std::string& backend);
    ~DepthEngine();
    DepthEngine(const DepthEngine&) = delete;
    DepthEngine& operator=(const DepthEngine&) = delete;

    // "cpu" or "cuda": what estimate() runs on; note: why (device, fallback).
    const std::string& backend() const { return backend_; }
    const std::string& note() const { return note_; }

    // Per-lens virtual depth (grid order). `selected`: targeted mode. The
    // prepared image of the frame stays available in prepared() (the
    // total-focus image uses it).
    std::vector<LensDepth> estimate(const RawView& raw, const MicroLensGrid& grid,
                                    const Vignetting& vignetting,
                                    const std::vector<uint8_t>* selected = nullptr);
    const PreparedImage& prepared() const { return image_; }
    // Kernel time of the last estimate on the GPU (0 on the CPU), ms.
    double last_gpu_kernel_ms() const { return gpu_kernel_ms_; }
    // The pixel noise model the matching cost is corrected with, when not
    // estimated from the frames (MatchParams::noise_auto): e.g. from the
    // camera description at the frame's gain (noise_from_description).
    // Invalid: no correction.
    void set_noise_model(const PixelNoise& n);
    // The model the last estimate was corrected with (valid false: none,
    // `why` says why).
    const PixelNoise& noise() const { return noise_; }

private:
    MatchParams p_;
    int threads_;
    std::string backend_, note_;
    PreparedImage image_;
    std::unique_ptr<cuda::Matcher> gpu_;
    uint64_t tables_grid_id_ = 0;  // MicroLensGrid::id() of tables_ (0: none)
    MatchTables tables_;
    double gpu_kernel_ms_ = 0;
    PixelNoise noise_;
    int frames_since_noise_ = 0;
};

}  // namespace nirtrack::depth
