#include "nirtrack/depth/depth_engine.h"

#include <algorithm>

#include "nirtrack/common/log.h"
#include "nirtrack/depth/cuda_backend.h"

namespace nirtrack::depth {

DepthEngine::DepthEngine(const MatchParams& p, int threads, const std::string& backend)
    : p_(p), threads_(threads), backend_("cpu") {
    // The noise model as given (noise_auto: estimated in estimate(); set_noise_model replaces it).
    noise_.dn_per_e = p.noise_dn_per_e;
    noise_.floor_dn2 = p.noise_floor_dn2;
    noise_.valid = p.noise_dn_per_e > 0 || p.noise_floor_dn2 > 0;
    if (!noise_.valid) noise_.why = "no noise model";
    if (backend == "cpu") {
        note_ = "CPU backend (" + std::to_string(threads) + " threads)";
        return;
    }
    std::string why;
    if (cuda::available(&why)) {
        backend_ = "cuda";
        gpu_ = std::make_unique<cuda::Matcher>();
        note_ = "CUDA backend on " + cuda::device_name();
    } else {
        note_ = (backend == "cuda" ? "CUDA backend asked for but not usable: " : "CPU backend (") + why +
                (backend == "cuda" ? "; running on the CPU" : ")");
    }
}

DepthEngine::~DepthEngine() = default;

void DepthEngine::set_noise_model(const PixelNoise& n) {
    noise_ = n;
}

std::vector<LensDepth> DepthEngine::estimate(const RawView& raw, const MicroLensGrid& grid,
                                             const Vignetting& vig, const std::vector<uint8_t>* selected) {
    if (p_.noise_auto) {
        // Re-estimated every noise_every frames on the whole frame (a
        // targeted selection holds too few pixels for the fit); kept between.
        if (frames_since_noise_ == 0 || !noise_.valid) {
            PixelNoise n = estimate_pixel_noise(raw, grid);
            if (n.valid || !noise_.valid) noise_ = n;
        }
        frames_since_noise_ = (frames_since_noise_ + 1) % std::max(1, p_.noise_every);
    }
    // The share of the expected noise the cost removes (MatchParams::noise_correction).
    const double share = noise_.valid ? p_.noise_correction : 0.0;
    prepare_image(raw, grid, vig, image_, selected, p_.presmooth, share * noise_.dn_per_e,
                  share * noise_.floor_dn2);
    // The neighbour table depends on the grid only; the selection flags are
    // rewritten in place every frame.
    const bool new_grid = grid.id() != tables_grid_id_;
    if (new_grid) {
        tables_ = make_tables(grid);
        tables_grid_id_ = grid.id();
    }
    select_lenses(tables_, selected);
    const kernel::Config c = kernel_config(grid, p_);
    std::vector<LensDepth> out;
    if (gpu_) {
        std::vector<kernel::Output> raw_out;
        std::string error;
        if (gpu_->run(image_, tables_, c, new_grid, raw_out, error)) {
            gpu_kernel_ms_ = gpu_->last_kernel_ms();
            out = to_lens_depth(raw_out);
        } else {
            log_error("CUDA backend failed (" + error + "); switching to the CPU backend");
            gpu_.reset();
            backend_ = "cpu";
            note_ = "CPU backend after a CUDA error: " + error;
        }
    }
    if (out.empty()) {
        gpu_kernel_ms_ = 0;
        out = match_prepared(image_, tables_, c, threads_);
    }
    filter_virtual_depth(grid, p_, out);
    return out;
}

}  // namespace nirtrack::depth
