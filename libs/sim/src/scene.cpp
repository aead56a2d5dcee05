#include "nirtrack/sim/scene.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace nirtrack::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;
const Eigen::Vector3d kHalfVolume{25.0, 25.0, 15.0};  // 50 x 50 x 30 mm, plenoptic axes

// The paper path in the plenoptic frame: for each of the 4 space diagonals of
// the box, centre -> corner a -> corner b -> centre.
Eigen::Vector3d paper_path_point(double s_mm, Eigen::Vector3d* direction) {
    const Eigen::Vector3d corners[4] = {{1, 1, 1}, {-1, 1, 1}, {1, -1, 1}, {-1, -1, 1}};
    const double half = kHalfVolume.norm();
    const double loop = 4 * 4 * half;
    s_mm = std::fmod(s_mm, loop);
    if (s_mm < 0) s_mm += loop;
    const int diagonal = static_cast<int>(s_mm / (4 * half));
    double u = s_mm - diagonal * 4 * half;
    const Eigen::Vector3d a = corners[diagonal].cwiseProduct(kHalfVolume);
    const Eigen::Vector3d unit = a.normalized();
    // 0..half: centre -> a; half..3 half: a -> -a; 3 half..4 half: -a -> centre
    if (u < half) {
        if (direction) *direction = unit;
        return unit * u;
    }
    if (u < 3 * half) {
        if (direction) *direction = -unit;
        return a - unit * (u - half);
    }
    if (direction) *direction = unit;
    return -a + unit * (u - 3 * half);
}
}  // namespace

double paper_path_length_mm() {
    return 16.0 * kHalfVolume.norm();
}

geometry::PlenopticGeometry plenoptic_preset(const std::string& name) {
    geometry::PlenopticGeometry g;
    g.main_lens_focal_mm = 50.0;
    if (name == "full") {
        g.sensor_width_px = 4080;
        g.sensor_height_px = 3068;
        g.pixel_size_mm = 0.0055;
        g.micro_image_pitch_px = 23.31;
        g.micro_image_diameter_px = 22.6;
        g.mla_to_sensor_mm = 0.325;
        g.mla_columns = 176;
        g.mla_rows = 152;
        g.lens_focal_mm = {0.578, 0.505, 0.552};
    } else {
        g.sensor_width_px = 1020;
        g.sensor_height_px = 767;
        g.pixel_size_mm = 0.022;
        g.micro_image_pitch_px = 11.655;
        g.micro_image_diameter_px = 11.2;
        g.mla_to_sensor_mm = 0.65;
        g.mla_columns = 88;
        g.mla_rows = 76;
        g.lens_focal_mm = {1.156, 1.010, 1.104};
    }
    // Far end of the 30 mm volume (z = 215 mm) at virtual depth 2 (total
    // covering), so the whole volume has |v| >= 2.
    const double z_far = 215.0;
    const double zi_far = g.main_lens_focal_mm * z_far / (z_far - g.main_lens_focal_mm);
    g.main_lens_to_mla_mm = zi_far - 2.0 * g.mla_to_sensor_mm;
    g.mla_rotation_rad = 0.0015;
    g.mla_offset_x_px = 0.5 * g.micro_image_pitch_px + 0.37;
    g.mla_offset_y_px = 0.5 * g.micro_image_pitch_px + 0.21;
    return g;
}

Rig make_rig(const ScenarioOptions& s) {
    Rig rig;
    const Eigen::Vector3d up(1.0, 0.0, 0.0);  // image up = world +x for both cameras
    rig.world_T_plenoptic = geometry::look_at(kWorkCenter + Eigen::Vector3d(0, 0, 200.0), kWorkCenter, up);
    rig.world_T_nir = geometry::look_at(kWorkCenter + Eigen::Vector3d(0.0, -60.0, 250.0), kWorkCenter, up);
    rig.nir.width_px = 2048;
    rig.nir.height_px = 1088;
    rig.nir.fx_px = rig.nir.fy_px = s.nir_focal_mm / s.nir_pixel_mm;
    rig.nir.cx_px = 1023.5 + 3.2;
    rig.nir.cy_px = 543.5 - 2.1;
    rig.nir.k1 = s.nir_k1;
    rig.nir.k2 = s.nir_k2;
    rig.nir.p1 = s.nir_p1;
    rig.nir.p2 = s.nir_p2;
    rig.plenoptic = plenoptic_preset(s.plenoptic_preset);
    return rig;
}

MotionSample motion_at(const ScenarioOptions& s, const Rig& rig, double t) {
    const Eigen::Matrix3d R = rig.world_T_plenoptic.linear();  // plenoptic axes in world
    MotionSample m{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
    if (s.motion_path == "paper") {
        Eigen::Vector3d dir;
        m.offset_mm = R * paper_path_point(s.speed_mm_s * t, &dir);
        m.velocity_mm_s = R * dir * s.speed_mm_s;
    } else if (s.motion_path == "circle") {
        const double w = s.speed_mm_s / s.circle_radius_mm;
        const Eigen::Vector3d p(s.circle_radius_mm * std::cos(w * t), s.circle_radius_mm * std::sin(w * t),
                                0);
        const Eigen::Vector3d v(-s.speed_mm_s * std::sin(w * t), s.speed_mm_s * std::cos(w * t), 0);
        m.offset_mm = R * p;
        m.velocity_mm_s = R * v;
    } else if (s.motion_path == "breathing") {
        // Asymmetric respiratory profile (cos^4 of half-phase, Lujan et al.):
        // quick inhale, long exhale plateau. Mostly along the plenoptic z axis.
        const double w = kPi / s.breathing_period_s;
        const double c = std::cos(w * t);
        const double z = s.periodic_amplitude_mm * (std::pow(c, 4) - 0.5);
        const double dz = s.periodic_amplitude_mm * 4 * std::pow(c, 3) * -std::sin(w * t) * w;
        m.offset_mm = R * Eigen::Vector3d(0, 0.3 * z, z);
        m.velocity_mm_s = R * Eigen::Vector3d(0, 0.3 * dz, dz);
    } else if (s.motion_path == "cardiac") {
        // Fundamental plus harmonics: sharp systole, slow diastole; peak speed
        // ~100 mm/s for 10 mm at 0.8 s.
        const double w = 2 * kPi / s.cardiac_period_s;
        const double a[3] = {0.5, 0.25, 0.12};
        double z = 0, dz = 0;
        for (int k = 0; k < 3; ++k) {
            z += a[k] * std::sin((k + 1) * w * t);
            dz += a[k] * (k + 1) * w * std::cos((k + 1) * w * t);
        }
        const double scale = s.periodic_amplitude_mm / 1.5;
        m.offset_mm = R * Eigen::Vector3d(0.2 * z * scale, 0, z * scale);
        m.velocity_mm_s = R * Eigen::Vector3d(0.2 * dz * scale, 0, dz * scale);
    }
    return m;
}

std::vector<Eigen::Vector2d> marker_layout(const ScenarioOptions& s) {
    const int n = s.marker_count;
    const int columns = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
    const int rows = (n + columns - 1) / columns;
    std::vector<Eigen::Vector2d> out;
    for (int k = 0; k < n; ++k) {
        const int r = k / columns, c = k % columns;
        out.emplace_back((c - 0.5 * (columns - 1)) * s.marker_spacing_mm,
                         (r - 0.5 * (rows - 1)) * s.marker_spacing_mm);
    }
    return out;
}

namespace {
// The surface's shape (tool frame): a static undulation plus a breathing-like
// bulge, both smooth and separable:
//   h = 0.6 fx(x) fy(y) + bulge(t) gx(x) gy(y),
//   fx = sin(a x + pa), fy = cos(b y + pb), g = exp(-v^2 / 2s^2).
constexpr double kUndulationMm = 0.6, kUndA = 0.21, kUndPhaseA = 0.4, kUndB = 0.17, kUndPhaseB = -0.2;
constexpr double kBulgeSigmaMm = 15.0;

// One axis' factors at v: the undulation's f, its derivative df, the bulge's g.
struct AxisFactors {
    double f, df, g;
};
AxisFactors x_factors(double x) {
    return {std::sin(x * kUndA + kUndPhaseA), kUndA * std::cos(x * kUndA + kUndPhaseA),
            std::exp(-x * x / (2 * kBulgeSigmaMm * kBulgeSigmaMm))};
}
AxisFactors y_factors(double y) {
    return {std::cos(y * kUndB + kUndPhaseB), -kUndB * std::sin(y * kUndB + kUndPhaseB),
            std::exp(-y * y / (2 * kBulgeSigmaMm * kBulgeSigmaMm))};
}

// An axis' factors tabulated at 0.01 mm and interpolated linearly (error
// below 1e-6 mm), so a ray's Newton step costs no transcendental function.
class AxisTable {
public:
    explicit AxisTable(AxisFactors (*factors)(double)) : at_(kSize) {
        for (int i = 0; i < kSize; ++i) at_[i] = factors(-kHalfMm + i * kStepMm);
    }
    // False outside the table.
    bool at(double v, AxisFactors& out) const {
        const double u = (v + kHalfMm) / kStepMm;
        if (!(u >= 0.0 && u < kSize - 1)) return false;
        const int i = static_cast<int>(u);
        const double w = u - i;
        const AxisFactors &a = at_[i], &b = at_[i + 1];
        out = {a.f + w * (b.f - a.f), a.df + w * (b.df - a.df), a.g + w * (b.g - a.g)};
        return true;
    }

private:
    static constexpr double kHalfMm = 64.0, kStepMm = 0.01;
    static constexpr int kSize = static_cast<int>(2 * kHalfMm / kStepMm) + 2;
    std::vector<AxisFactors> at_;
};

const AxisTable& x_table() {
    static const AxisTable t(x_factors);
    return t;
}
const AxisTable& y_table() {
    static const AxisTable t(y_factors);
    return t;
}
}  // namespace

TissueSurface::TissueSurface(const ScenarioOptions& s, double t)
    : tissue_(s.scene_kind == "tissue"),
      bulge_mm_(s.tissue_bulge_mm * 0.5 * (1 - std::cos(2 * kPi * t / s.tissue_bulge_period_s))) {}

double TissueSurface::height(double x, double y) const {
    if (!tissue_) return 0.0;
    const AxisFactors fx = x_factors(x), fy = y_factors(y);
    return kUndulationMm * fx.f * fy.f + bulge_mm_ * fx.g * fy.g;
}

double TissueSurface::height(double x, double y, double& dh_dx, double& dh_dy) const {
    if (!tissue_) {
        dh_dx = dh_dy = 0.0;
        return 0.0;
    }
    AxisFactors fx, fy;
    if (!x_table().at(x, fx) || !y_table().at(y, fy)) {  // outside the tables: the closed form
        fx = x_factors(x);
        fy = y_factors(y);
    }
    const double g = bulge_mm_ * fx.g * fy.g;
    const double inv_s2 = 1.0 / (kBulgeSigmaMm * kBulgeSigmaMm);
    dh_dx = kUndulationMm * fx.df * fy.f - x * inv_s2 * g;
    dh_dy = kUndulationMm * fx.f * fy.df - y * inv_s2 * g;
    return kUndulationMm * fx.f * fy.f + g;
}

double surface_height_mm(const ScenarioOptions& s, double x, double y, double t) {
    return TissueSurface(s, t).height(x, y);
}

SceneState scene_at(const ScenarioOptions& s, const Rig& rig, double t) {
    SceneState st;
    st.t_s = t;
    const MotionSample m = motion_at(s, rig, t);
    st.world_T_tool = geometry::translation(kWorkCenter + m.offset_mm);
    st.world_T_tool.linear() = tool_rotation(s, rig.world_T_plenoptic.linear(), t);
    const double brightness = std::pow(0.74, s.marker_age_days / 7.0);
    const auto layout = marker_layout(s);
    const auto built = built_markers(s, static_cast<int>(layout.size()));
    const TissueSurface surface(s, t);
    const LayerFilm film(s);
    for (size_t k = 0; k < layout.size(); ++k) {
        SceneMarker mk;
        mk.id = static_cast<uint32_t>(k);
        const double x = layout[k].x() + built[k].offset_mm.x(), y = layout[k].y() + built[k].offset_mm.y();
        double hx = 0, hy = 0;
        const double h = surface.height(x, y, hx, hy) + built[k].offset_mm.z();
        mk.position_world_mm = st.world_T_tool * Eigen::Vector3d(x, y, h);
        mk.normal_world = st.world_T_tool.linear() * Eigen::Vector3d(-hx, -hy, 1.0).normalized();
        mk.brightness = brightness * built[k].brightness_factor;
        mk.radius_mm = s.marker_radius_mm * built[k].radius_factor;
        mk.layer_ratio = film.ratio(x, y, t, &mk.layer_gradient_per_mm);
        st.markers.push_back(mk);
    }
    if (s.occlusion_kind == "blood") {
        st.layer_transmission = s.blood_transmission;
        st.layer_blur_mm = s.blood_blur_mm;
    } else if (s.occlusion_kind == "tissue") {
        st.layer_transmission = s.tissue_transmission;
        st.layer_blur_mm = s.tissue_blur_mm;
    } else if (s.occlusion_kind == "tool_pass") {
        // A shaft above the markers (along world y at angle 0), crossing at right angles to itself
        // (along +x at angle 0), from 60 mm before the fixture's centre.
        st.shaft_present = true;
        st.shaft_radius_mm = s.tool_shaft_radius_mm;
        const double a = s.tool_pass_angle_deg * kPi / 180.0;
        st.shaft_direction_world = Eigen::Vector3d(-std::sin(a), std::cos(a), 0);
        const Eigen::Vector3d across(std::cos(a), std::sin(a), 0);
        const double x = -60.0 + s.tool_pass_speed_mm_s * (t - s.tool_pass_start_s);
        st.shaft_point_world =
            kWorkCenter + m.offset_mm + x * across + Eigen::Vector3d(0, 0, s.tool_pass_height_mm);
        if (t < s.tool_pass_start_s) st.shaft_present = false;
    } else if (s.occlusion_kind == "splash" || s.occlusion_kind == "fold") {
        const double since = t - s.occlusion_start_s;
        const Eigen::Matrix3d R = st.world_T_tool.linear();
        st.cover_normal_world = R * Eigen::Vector3d::UnitZ();
        if (s.occlusion_kind == "splash" && since >= 0) {
            // Lands at once; washed off (irrigation) over 0.5 s after its duration: thinner, then gone.
            const double wash = std::clamp((since - s.occlusion_duration_s) / 0.5, 0.0, 1.0);
            if (wash < 1.0) {
                st.cover = SceneState::Cover::kDisc;
                st.cover_point_world = st.world_T_tool * Eigen::Vector3d(s.splash_x_mm, s.splash_y_mm, 0.0);
                st.cover_radius_mm = s.splash_radius_mm;
                const double d = s.splash_thickness_mm * (1.0 - wash);
                st.cover_transmission = std::exp(-2.0 * kBloodMuEffPerMm * d);
                st.cover_blur_mm = 0.5 * d;  // forward scatter (g 0.989): a blur of about half the depth
                st.cover_background_factor =
                    0.5 + 0.5 * std::exp(-2.0 * d);  // blood reflects less than tissue
            }
        } else if (s.occlusion_kind == "fold" && since >= 0) {
            // The flap's edge comes from 40 mm before the centre to fold_reach_mm past it, stays, goes back.
            const double from = -40.0, to = s.fold_reach_mm, travel = std::max(0.0, to - from);
            const double come = travel / s.fold_speed_mm_s;
            double edge = from;
            if (since < come)
                edge = from + s.fold_speed_mm_s * since;
            else if (since < come + s.occlusion_duration_s)
                edge = to;
            else
                edge = to - s.fold_speed_mm_s * (since - come - s.occlusion_duration_s);
            if (edge > from) {
                const double a = s.fold_angle_deg * kPi / 180.0;
                const Eigen::Vector3d dir(std::cos(a), std::sin(a), 0);
                st.cover = SceneState::Cover::kHalfPlane;
                st.cover_axis_world = R * dir;
                st.cover_along_world = R * Eigen::Vector3d(-dir.y(), dir.x(), 0);
                st.cover_point_world = st.world_T_tool * Eigen::Vector3d(edge * dir.x(), edge * dir.y(), 0.0);
                st.cover_transmission = std::exp(-2.0 * kMuscleMuEffPerMm * s.fold_thickness_mm);
                st.cover_blur_mm = 0.3 * s.fold_thickness_mm;
                st.cover_background_factor = 1.0;
            }
        }
    }
    if (s.board_enabled && !s.board_poses.empty()) {
        const int index = board_pose_index(s, t);
        Transform pose;
        if (index >= 0 && parse_pose(s.board_poses[static_cast<size_t>(index)], pose)) {
            st.board_visible = true;
            st.world_T_board = pose;
        }
    }
    return st;
}

bool parse_pose(const std::string& text, Transform& pose, double* hold_s) {
    std::istringstream in(text);
    double v[6];
    for (double& x : v) {
        if (!(in >> x)) return false;
    }
    double hold = 0;
    std::string extra;
    if (in >> extra) {
        if (extra != "hold" || !(in >> hold) || !(hold > 0) || !std::isfinite(hold)) return false;
        if (in >> extra) return false;
    }
    if (hold_s) *hold_s = hold;
    const double d2r = kPi / 180.0;
    pose = geometry::translation({v[0], v[1], v[2]}) * geometry::rotation({0, 0, 1}, v[5] * d2r) *
           geometry::rotation({0, 1, 0}, v[4] * d2r) * geometry::rotation({1, 0, 0}, v[3] * d2r);
    return true;
}

int board_pose_index(const ScenarioOptions& s, double t) {
    std::vector<double> hold(s.board_poses.size(), s.board_pose_period_s);
    double cycle = 0;
    for (size_t i = 0; i < hold.size(); ++i) {
        Transform unused;
        double h = 0;
        if (parse_pose(s.board_poses[i], unused, &h) && h > 0) hold[i] = h;
        cycle += hold[i];
    }
    if (!(cycle > 0)) return -1;
    double r = std::fmod(std::max(0.0, t), cycle);
    for (size_t i = 0; i < hold.size(); ++i) {
        if (r < hold[i]) return static_cast<int>(i);
        r -= hold[i];
    }
    return static_cast<int>(hold.size()) - 1;
}

}  // namespace nirtrack::sim
