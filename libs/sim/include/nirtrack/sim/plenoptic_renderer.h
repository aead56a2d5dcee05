// Raw images of a focused plenoptic camera, rendered by tracing, for every
// sensor pixel, the chief ray through its micro-lens centre and the thin main
// lens into the scene (the approach of comsee-research/prism on GitHub).
//
// The scene for this camera: the textured fixture plate (or the deforming
// tissue patch), the marker domes on it (their true height, so depth at a
// marker is right), the optional checkerboard, the tool shaft, and a
// textured table 40 mm below the fixture. Surfaces are Lambertian under
// uniform light; micro-images are vignetted towards their rim and pixels
// outside the usable micro-image diameter are dark. Shot and read noise as
// for the NIR camera. Micro-lenses are pinholes: the defocus blur that differs
// between the three lens types is not modelled (docs/simulation.md). On the
// realistic preset a frame integrates the moving scene over its exposure
// (motion blur, up to 3 sub-steps).
#pragma once

#include <cstdint>
#include <vector>

#include "nirtrack/sim/noise.h"
#include "nirtrack/sim/scene.h"
#include "nirtrack/sim/texture.h"

namespace nirtrack::sim {

class PlenopticRenderer {
public:
    // The sensor's photon transfer (also in the camera description).
    static constexpr double kDnPerElectron = 0.08;  // at the reference gain
    static constexpr double kReferenceGain = 10.0;
    PlenopticRenderer(const ScenarioOptions& scenario, const Rig& rig);

    // Renders a sensor_width x sensor_height mono8 raw frame. If `depth_mm` is
    // not null it receives the true z (plenoptic frame, mm) of each pixel's
    // ray hit (NaN for dark pixels), for tests and ground truth.
    void render(const SceneState& scene, double exposure_us, double gain, uint64_t frame_index, uint8_t* out,
                int stride, std::vector<float>* depth_mm = nullptr);

    // The bench's stand-in for a depth service ("oracle depth"): true z
    // (plenoptic frame, mm) and albedo (0..255) on a pinhole grid in the
    // plenoptic frame, p = ((u - cx)/fx z, (v - cy)/fy z, z) -- the convention
    // of DepthImage. NaN where the ray hits nothing.
    void render_depth(const SceneState& scene, int width, int height, double fx, double fy, double cx,
                      double cy, float* depth_mm, uint8_t* intensity);

    int width() const { return rig_.plenoptic.sensor_width_px; }
    int height() const { return rig_.plenoptic.sensor_height_px; }

private:
    struct PixelRay {
        float ox, oy, oz;  // origin on the main lens, world frame
        float dx, dy, dz;  // direction, world frame
        float vignette;    // 0 = dark pixel
    };
    void prepare_frame(const SceneState& scene);
    // The chief ray of a sensor pixel (world frame) and its vignetting; false for a dark pixel.
    bool pixel_ray(int x, int y, Eigen::Vector3d& origin, Eigen::Vector3d& dir, float& vignette) const;
    // Realistic preset: the sub-step times of an exposure centred on the scene's time (an odd
    // number, the middle one the scene's), enough that the plate moves at most 0.25 mm between
    // two, at most 3; one on the ideal preset or for a still scene.
    std::vector<double> exposure_times(const SceneState& scene, double exposure_us) const;
    float shade(const SceneState& scene, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                double* hit_z_plenoptic) const;

    ScenarioOptions scenario_;
    Rig rig_;
    NoiseTable noise_;
    Texture plate_texture_, table_texture_;
    std::vector<float> signal_;  // motion blur: the other sub-steps' signal, summed
    std::vector<PixelRay> rays_;
    struct FrameConstants {
        Transform tool_T_world, board_T_world, plenoptic_T_world;
        bool tissue = false;
        TissueSurface surface;  // the surface at the frame's time
        std::vector<Eigen::Vector3d> markers_tool;
        std::vector<double> marker_radii_mm;  // as built
    };
    FrameConstants frame_;  // precomputed for the bench preset (empty: computed on the fly)
};

}  // namespace nirtrack::sim
