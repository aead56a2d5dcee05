// Physically modelled NIR camera images (the paper's Basler acA2000-50gmNIR
// behind an 845 nm band-pass filter, 760 nm excitation).
//
// Radiometry, per pixel: the scene gives a reference signal S_ref in DN at the
// paper's settings (50,000 us, raw gain 40): tissue background ~45 DN
// (autofluorescence and filter leakage, static texture), fluorescent marker
// domes up to marker_peak_dn (235). Electrons e = S_ref / k40 * t/50,000 us
// (k40 = dn_per_e_at_gain_40), with Poisson shot noise (Gaussian, var = e) and
// read noise; DN = e * k40 * gain/40, rounded and clipped to 0..255 (8-bit
// saturation). So exposure and gain really change the image: doubling either
// doubles the signal, but only exposure improves the signal-to-noise ratio.
//
// A marker is a dome of radius r: emission along the line of sight through it
// is proportional to sqrt(1 - (rho/r)^2). It is rendered pixel-integrated
// (4 x 4 samples per pixel) around its true (distorted) projection, then
// blurred by the optics (sigma 0.5 px) and by the occluding layer (blood or
// tissue: transmission and scatter sigma in mm), so a noise-free marker's
// intensity centroid is its projection. A tool shaft (tool_pass) is opaque.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "nirtrack/sim/noise.h"
#include "nirtrack/sim/scene.h"
#include "nirtrack/sim/texture.h"

namespace nirtrack::sim {

struct MarkerTruth {
    uint32_t id = 0;
    Eigen::Vector2d pixel;  // true projection of the dome centre (distorted pixels)
    Eigen::Vector3d position_nir_mm;
    bool in_view = false;
    double visibility = 1.0;  // 1 unoccluded .. 0 hidden (by the shaft)
    double peak_dn = 0.0;     // noise-free peak of the marker in this frame
};

struct NirFrameTruth {
    std::vector<MarkerTruth> markers;
};

class NirRenderer {
public:
    NirRenderer(const ScenarioOptions& scenario, const Rig& rig);

    // Renders a width x height mono8 frame into `out` (rows `stride` bytes
    // apart). `frame_index` selects the noise realisation.
    NirFrameTruth render(const SceneState& scene, double exposure_us, double gain, uint64_t frame_index,
                         uint8_t* out, int stride);

    int width() const { return rig_.nir.width_px; }
    int height() const { return rig_.nir.height_px; }

private:
    void prepare_background(double exposure_us, double gain, double transmission);
    float noisy(float mean_dn, float noise) const;

    ScenarioOptions scenario_;
    Rig rig_;
    NoiseTable noise_;
    std::vector<float> background_ref_;  // S_ref of the background, DN
    // Cache of pre-noised background frames for the current settings.
    std::vector<std::vector<uint8_t>> background_frames_;
    size_t valid_background_frames_ = 0;  // realisations made for the current settings
    double cached_exposure_ = -1, cached_gain_ = -1, cached_transmission_ = -1;
    double signal_scale_ = 1.0;          // DN per reference DN (exposure x gain)
    double electrons_per_ref_dn_ = 1.0;  // electrons per reference DN at this exposure
    double dn_per_e_ = 0.1;
    std::vector<float> window_, scratch_, line_;  // marker rendering buffers (reused)
    std::vector<float>
        ray_map_;  // undistorted (x/z, y/z) of every pixel centre, made when a board is first drawn
};

}  // namespace nirtrack::sim
