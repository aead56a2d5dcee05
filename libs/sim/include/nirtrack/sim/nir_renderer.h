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
//
// On the realistic preset (realism.h) the renderer adds: the dome seen
// obliquely (the line-of-sight chord through a hemisphere on the tilted
// surface, so that it is foreshortened and its centroid leaves the base's
// projection), motion blur (the dome integrated over sub-steps of the
// exposure), depth-of-field blur, cos^4 vignetting, the lens's distortion
// outside the plumb-bob model, the sensor's fixed pattern (PRNU, DSNU, hot and
// dead pixels), dark current, full well, row noise, and the operating lights'
// ambient NIR with its 100 Hz flicker.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "nirtrack/sim/noise.h"
#include "nirtrack/sim/realism.h"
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
    // The same frame read out at 12 bits (0..4095: 16 codes for each of the 8-bit readout's, the
    // same noise), into 16-bit pixels (rows `stride_px` pixels apart). The truth's peak_dn stays on
    // the 8-bit scale.
    NirFrameTruth render12(const SceneState& scene, double exposure_us, double gain, uint64_t frame_index,
                           uint16_t* out, int stride_px);

    int width() const { return rig_.nir.width_px; }
    int height() const { return rig_.nir.height_px; }
    // The sensor's fixed pattern (realistic preset; empty on the ideal one).
    const SensorPattern& sensor() const { return pattern_; }

private:
    template <typename Px>
    NirFrameTruth render_frame(const SceneState& scene, double exposure_us, double gain, uint64_t frame_index,
                               Px* out, int stride, int bits);
    void prepare_background(double exposure_us, double gain, double transmission, int bits);
    float noisy(float mean_dn, float noise) const;
    // Realistic preset: the DN of pixel i for a reference signal (fixed
    // pattern, ambient light, dark current, full well, shot and read noise).
    // ambient_scale: the share of the lights' NIR the surface there reflects.
    float noisy_at(float ref_dn, size_t i, float noise, float ambient_scale = 1.0f) const;
    bool project(const Eigen::Vector3d& p_nir, Eigen::Vector2d& pixel) const;
    // Multiplies the marker's window by the layer's transmission relative to its value at the marker.
    void layer_ramp(const SceneState& scene, const SceneMarker& m, double log_t, double dx0, double dy0,
                    int ww);
    // Realistic dome: fills window_ (ww x ww from pixel x0, y0) with the
    // exposure-averaged, pixel-integrated line-of-sight chord through the
    // dome, relative to its frontal peak.
    void realistic_dome(const SceneMarker& marker, int x0, int y0, int ww);
    // Realistic preset: image speed of the fastest marker or surface corner over the exposure, px/s.
    double marker_image_speed(const SceneState& scene, double exposure_us) const;
    // Realistic preset: the fixture / patch surface as the NIR camera sees it
    // (its own texture and glints, moving with it, averaged over the
    // exposure), drawn over the static background; fills surface_ref_.
    template <typename Px>
    void render_surface(const SceneState& scene, double exposure_us, uint64_t frame_index, Px* out,
                        int stride);
    // The reference signal (vignetted) of the scene behind the markers at a pixel.
    float surface_ref(int x, int y) const;
    // Undistorted normalised coordinates of a pixel from a coarse map (realistic).
    Eigen::Vector2d normalised_coarse(double x, double y) const;

    ScenarioOptions scenario_;
    Rig rig_;
    bool realistic_ = false;
    NirLens lens_;
    SensorPattern pattern_;
    LayerFilm film_;               // the occlusion layer's thickness over the surface (realistic)
    std::vector<float> vignette_;  // realistic: cos^4 per pixel
    Texture surface_texture_, slope_x_, slope_y_;  // realistic: the surface's NIR texture and micro-slopes
    double slope_scale_ = 1.0;                     // texture units -> slope (rms wet_slope_deg)
    std::vector<float> coarse_rays_;               // normalised coordinates every kCoarse px
    int coarse_w_ = 0;
    int surface_x0_ = 0, surface_y0_ = 0, surface_w_ = 0, surface_h_ = 0;
    std::vector<float> surface_ref_;  // this frame's surface, vignetted reference DN (NaN: off it)
    std::vector<float> surface_nodes_, surface_cover_;  // its signal and coverage on the node grid (reused)
    std::vector<float> surface_glint_,
        surface_film_;                             // ... the glints' part of the signal, the film's factor
    std::vector<Eigen::Vector2f> surface_points_;  // ... the nodes' points on the plate (tool frame, mm)
    double exposure_s_ = 0.05;
    std::vector<double> substeps_;                           // this frame's sub-step times (realistic)
    std::vector<std::vector<SceneMarker>> substep_markers_;  // ... and the markers at each
    NoiseTable noise_;
    std::vector<float> background_ref_;  // S_ref of the background, DN
    // Cache of pre-noised background frames for the current settings.
    std::vector<std::vector<uint8_t>> background_frames_;     // 8-bit readout
    std::vector<std::vector<uint16_t>> background_frames12_;  // 12-bit readout
    size_t valid_background_frames_ = 0;                      // realisations made for the current settings
    double cached_exposure_ = -1, cached_gain_ = -1, cached_transmission_ = -1;
    int cached_bits_ = 0;
    double dn_scale_ = 1.0;              // DN of this readout per DN of the 8-bit one
    double max_dn_ = 255.0;              // its full scale
    double signal_scale_ = 1.0;          // DN per reference DN (exposure x gain)
    double electrons_per_ref_dn_ = 1.0;  // electrons per reference DN at this exposure
    double dn_per_e_ = 0.1;
    std::vector<float> window_, scratch_, line_;  // marker rendering buffers (reused)
    std::vector<float>
        ray_map_;  // undistorted (x/z, y/z) of every pixel centre, made when a board is first drawn
};

}  // namespace nirtrack::sim
