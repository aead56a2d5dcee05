#include "nirtrack/calibration/raytrix_calibration.h"

#include <tinyxml2.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "nirtrack/calibration/plenoptic_description_file.h"
#include "nirtrack/geometry/plenoptic_geometry.h"

namespace nirtrack::calibration {

namespace {

using tinyxml2::XMLElement;

constexpr double kRowStep = 0.86602540378443864676;  // sqrt(3) / 2

// Thrown inside the parser only, caught at its boundary.
struct ParseError {
    std::string message;
};

std::string where(const std::string& source, const XMLElement* e) {
    return source + ":" + std::to_string(e->GetLineNum()) + ": <" + e->Name() + ">";
}

std::string fmt(double v) {
    std::ostringstream o;
    o.precision(6);
    o << v;
    return o.str();
}

class Parser {
public:
    explicit Parser(std::string source) : source_(std::move(source)) {}

    [[noreturn]] void fail(const XMLElement* e, const std::string& what) const {
        throw ParseError{where(source_, e) + ": " + what};
    }

    double number(const XMLElement* e) const {
        const char* t = e->GetText();
        std::string s = t ? t : "";
        s.erase(0, s.find_first_not_of(" \t\r\n"));
        s.erase(s.find_last_not_of(" \t\r\n") + 1);
        if (s.empty()) fail(e, "has no number");
        char* end = nullptr;
        errno = 0;
        const double v = std::strtod(s.c_str(), &end);
        if (end != s.c_str() + s.size() || errno == ERANGE || !std::isfinite(v))
            fail(e, "'" + s + "' is not a finite number");
        return v;
    }

    // The one child `name` of `parent`; an error if missing or repeated.
    const XMLElement* child(const XMLElement* parent, const char* name) const {
        const XMLElement* c = parent->FirstChildElement(name);
        if (!c) fail(parent, std::string("has no <") + name + ">");
        if (c->NextSiblingElement(name))
            fail(c->NextSiblingElement(name), std::string("repeated inside <") + parent->Name() + ">");
        return c;
    }

    void units(const XMLElement* e, const char* expected) const {
        const char* u = e->Attribute("units");
        if (u && std::strcmp(u, expected) != 0)
            fail(e, std::string("units '") + u + "', expected '" + expected + "'");
    }

    double scalar(const XMLElement* e, const char* unit) const {
        units(e, unit);
        return number(e);
    }

    Eigen::Vector2d vec(const XMLElement* e, const char* unit) const {
        units(e, unit);
        return {number(child(e, "x")), number(child(e, "y"))};
    }

    const std::string& source() const { return source_; }

private:
    std::string source_;
};

}  // namespace

double RaytrixCalibration::virtual_depth_min() const {
    double v = std::numeric_limits<double>::infinity();
    for (const auto& t : lens_types) v = std::min(v, t.virtual_depth_min);
    return v;
}

double RaytrixCalibration::virtual_depth_max() const {
    double v = 0;
    for (const auto& t : lens_types) v = std::max(v, t.virtual_depth_max);
    return v;
}

Result<RaytrixCalibration> parse_raytrix_calibration(const std::string& xml, const std::string& source) {
    using R = Result<RaytrixCalibration>;
    tinyxml2::XMLDocument doc;
    if (doc.Parse(xml.data(), xml.size()) != tinyxml2::XML_SUCCESS) {
        const char* why = doc.ErrorStr();
        return R::error(source + ":" + std::to_string(doc.ErrorLineNum()) + ": malformed XML (" +
                        (why ? why : doc.ErrorName()) + ")");
    }
    const XMLElement* root = doc.RootElement();
    if (!root) return R::error(source + ": no XML element");
    if (std::strcmp(root->Name(), "RayCalibData") != 0) {
        return R::error(where(source, root) +
                        ": not a Raytrix calibration (the root element must be <RayCalibData>)");
    }
    Parser p(source);
    RaytrixCalibration c;
    c.source = source;
    try {
        c.version = root->Attribute("version") ? root->Attribute("version") : "";
        // Every known element once (lens_type: one per type).
        static const std::set<std::string> known = {
            "offset",      "diameter",    "rotation",      "lens_border", "tcp",
            "lens_base_x", "lens_base_y", "sub_grid_base", "distortion",  "lens_type"};
        for (const XMLElement* e = root->FirstChildElement(); e; e = e->NextSiblingElement()) {
            if (!known.count(e->Name())) {
                c.unused.push_back("<" + std::string(e->Name()) + "> (line " +
                                   std::to_string(e->GetLineNum()) +
                                   "): not a field this reader knows; ignored");
            }
        }
        c.offset_px = p.vec(p.child(root, "offset"), "pix");
        c.diameter_px = p.scalar(p.child(root, "diameter"), "pix");
        c.rotation_rad = p.scalar(p.child(root, "rotation"), "rad");
        c.lens_border_px = p.scalar(p.child(root, "lens_border"), "pix");
        c.lens_base_x = p.vec(p.child(root, "lens_base_x"), "lens");
        c.lens_base_y = p.vec(p.child(root, "lens_base_y"), "lens");
        // Optional in older files: tcp, sub_grid_base, distortion.
        if (root->FirstChildElement("tcp")) {
            c.tcp_virtual_depth = p.scalar(p.child(root, "tcp"), "virtual_depth");
            c.unused.push_back(
                "tcp = " + fmt(c.tcp_virtual_depth) +
                " (total covering plane, virtual depth): not used; the total-focus image is rendered at each "
                "lens's own depth");
        }
        if (root->FirstChildElement("sub_grid_base"))
            c.sub_grid_base = p.vec(p.child(root, "sub_grid_base"), "lens");
        if (const XMLElement* d = root->FirstChildElement("distortion")) {
            if (d->NextSiblingElement("distortion")) p.fail(d->NextSiblingElement("distortion"), "repeated");
            c.distortion_type = d->Attribute("type") ? d->Attribute("type") : "";
            if (const XMLElement* f = d->FirstChildElement("function"); f && f->GetText())
                c.distortion_function = f->GetText();
            for (const XMLElement* q = d->FirstChildElement("parameter"); q;
                 q = q->NextSiblingElement("parameter")) {
                const int count = q->IntAttribute("count", -1);
                // <parameter count="0">0</parameter>: no parameters.
                if (count == 0) continue;
                c.distortion_parameters.push_back(p.number(q));
            }
            if (const XMLElement* o = d->FirstChildElement("offset"))
                c.distortion_offset_px = p.vec(o, "pix");
            const bool identity = c.distortion_function == "constant" ||
                                  std::all_of(c.distortion_parameters.begin(), c.distortion_parameters.end(),
                                              [](double v) { return v == 0.0; });
            c.unused.push_back(
                "distortion (" + c.distortion_type + ", " +
                (c.distortion_function.empty() ? std::string("no function") : c.distortion_function) + ", " +
                std::to_string(c.distortion_parameters.size()) + " parameters): " +
                (identity ? "identity, nothing to apply"
                          : "NOT applied -- micro-image centres are taken as undistorted; expect depth "
                            "errors towards the image corners"));
        }
        std::map<int, RaytrixLensType> types;
        for (const XMLElement* e = root->FirstChildElement("lens_type"); e;
             e = e->NextSiblingElement("lens_type")) {
            const char* id_text = e->Attribute("id");
            char* end = nullptr;
            const long id = id_text ? std::strtol(id_text, &end, 10) : -1;
            if (!id_text || *end != '\0' || id < 0 || id > 7) p.fail(e, "needs an attribute id in 0..7");
            if (types.count(static_cast<int>(id)))
                p.fail(e, "lens type id " + std::to_string(id) + " given twice");
            RaytrixLensType t;
            t.id = static_cast<int>(id);
            t.offset_lens = p.vec(p.child(e, "offset"), "lens");
            const XMLElement* range = p.child(e, "depth_range");
            p.units(range, "virtual_depth");
            t.virtual_depth_min = p.number(p.child(range, "min"));
            t.virtual_depth_max = p.number(p.child(range, "max"));
            if (!(t.virtual_depth_min > 0) || !(t.virtual_depth_max > t.virtual_depth_min)) {
                p.fail(range, "virtual-depth range [" + fmt(t.virtual_depth_min) + ", " +
                                  fmt(t.virtual_depth_max) + "] must have 0 < min < max");
            }
            types[t.id] = t;
        }
        int expect = 0;
        for (const auto& [id, t] : types) {
            if (id != expect++)
                return R::error(source + ": lens type ids must be 0.." + std::to_string(types.size() - 1));
            c.lens_types.push_back(t);
        }
        if (c.lens_types.empty()) p.fail(root, "has no <lens_type>");
    } catch (const ParseError& e) {
        return R::error(e.message);
    }
    if (!(c.diameter_px > 2))
        return R::error(source + ": micro-image diameter " + fmt(c.diameter_px) + " px must exceed 2 px");
    if (!(c.lens_border_px >= 0) || c.lens_border_px >= 0.5 * c.diameter_px - 1) {
        return R::error(source + ": lens border " + fmt(c.lens_border_px) +
                        " px leaves no usable micro-image (diameter " + fmt(c.diameter_px) + " px)");
    }
    if (std::abs(c.rotation_rad) > 0.5) {
        return R::error(source + ": grid rotation " + fmt(c.rotation_rad) +
                        " rad is implausible (|rotation| <= 0.5 rad)");
    }
    return R(std::move(c));
}

Result<RaytrixCalibration> read_raytrix_calibration(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) return Result<RaytrixCalibration>::error(path + ": cannot open (" + std::strerror(errno) + ")");
    std::ostringstream text;
    text << f.rdbuf();
    // A calibration is a few kB; refuse to parse anything huge.
    if (text.str().size() > (4u << 20))
        return Result<RaytrixCalibration>::error(path + ": larger than 4 MiB, not a calibration");
    return parse_raytrix_calibration(text.str(), path);
}

bool is_raytrix_calibration_file(const std::string& path) {
    std::ifstream f(path);
    std::string head(512, '\0');
    f.read(head.data(), static_cast<std::streamsize>(head.size()));
    head.resize(static_cast<size_t>(f.gcount()));
    return head.find("<RayCalibData") != std::string::npos;
}

Result<msg::PlenopticDescription> description_from_raytrix(const RaytrixCalibration& c,
                                                           const RaytrixCameraOptions& o) {
    using R = Result<msg::PlenopticDescription>;
    const std::string who = c.source + ": ";
    if (o.sensor_width_px < 8 || o.sensor_height_px < 8) {
        return R::error(
            who + "the frame size is needed to place the grid (the XML gives offsets from the image centre)");
    }
    // A row-aligned hexagonal grid: base x one lens along the row, base y one
    // row on (half a lens along, sqrt(3)/2 across; up or down is the same grid).
    const double tol = 1e-3;
    if ((c.lens_base_x - Eigen::Vector2d(1, 0)).norm() > tol ||
        std::abs(std::abs(c.lens_base_y.x()) - 0.5) > tol ||
        std::abs(std::abs(c.lens_base_y.y()) - kRowStep) > tol) {
        return R::error(
            who + "lens grid bases (" + fmt(c.lens_base_x.x()) + ", " + fmt(c.lens_base_x.y()) + ") and (" +
            fmt(c.lens_base_y.x()) + ", " + fmt(c.lens_base_y.y()) +
            ") are not a row-aligned hexagonal grid ((1, 0) and (+-0.5, +-0.866)); only that is supported");
    }
    if (c.lens_types.size() != 3) {
        return R::error(who + std::to_string(c.lens_types.size()) +
                        " lens types; the depth service handles 3");
    }
    const bool optics = o.pixel_size_mm > 0 && o.main_lens_focal_mm > 0 && o.main_lens_to_mla_mm > 0 &&
                        o.mla_to_sensor_mm > 0;
    const int w = static_cast<int>(o.sensor_width_px), h = static_cast<int>(o.sensor_height_px);
    const double p = c.diameter_px;
    // The origin lens on the sensor (y up in the XML, down in pixels), and the
    // grid's lens (0, 0) an even number of rows above it and far enough left
    // and up that the grid covers the frame whatever the rotation.
    const Eigen::Vector2d origin(0.5 * (w - 1) + c.offset_px.x(), 0.5 * (h - 1) - c.offset_px.y());
    const double rot = 0.0 - c.rotation_rad;  // the description's rotation is clockwise on the image (y down)
    const double cr = std::cos(rot), sr = std::sin(rot);
    const auto rotate = [&](const Eigen::Vector2d& v) {
        return Eigen::Vector2d(cr * v.x() - sr * v.y(), sr * v.x() + cr * v.y());
    };
    const double reach = std::hypot(w, h) + 2 * p;
    int j0 = static_cast<int>(std::ceil(reach / (kRowStep * p)));
    j0 += j0 & 1;
    const int i0 = static_cast<int>(std::ceil(reach / p)) + 1;
    const Eigen::Vector2d corner = origin - rotate(Eigen::Vector2d(i0 * p, j0 * kRowStep * p));
    geometry::PlenopticGeometry g;
    g.sensor_width_px = w;
    g.sensor_height_px = h;
    g.micro_image_pitch_px = p;
    g.micro_image_diameter_px = p - 2 * c.lens_border_px;
    g.mla_rotation_rad = rot;
    g.mla_offset_x_px = corner.x();
    g.mla_offset_y_px = corner.y();
    g.mla_columns = 2 * i0 + 2;
    g.mla_rows = 2 * j0 + 2;
    // Without the optics: nominal values with d << D, so that lens centres and
    // micro-image centres coincide within 0.1 % (Raytrix's virtual depth is
    // micro-image diameter / disparity) and virtual depth round-trips.
    g.pixel_size_mm = optics ? o.pixel_size_mm : 0.001;
    g.main_lens_focal_mm = optics ? o.main_lens_focal_mm : 100.0;
    g.main_lens_to_mla_mm = optics ? o.main_lens_to_mla_mm : 110.0;
    g.mla_to_sensor_mm = optics ? o.mla_to_sensor_mm : 0.11;
    g.lens_focal_mm = {1.0, 1.0, 1.0};
    if (const std::string why = g.validate(); !why.empty()) return R::error(who + why);

    // Lens types: each type's offset (a, b) from the origin lens is in grid
    // coordinates, a along base_x - base_y and b along base_x (y up in the
    // XML, down in pixels) -- PlenopticToolbox 2.0's reading, and the one the
    // R42 sample confirms: with it the type whose range holds the scene has
    // the sharpest micro-images (docs/depth.md). Read as a plain (x, y)
    // vector, offset (1, 0) would be the right neighbour, another type.
    const Eigen::Vector2d base_a = c.lens_base_x - c.lens_base_y;
    const Eigen::Vector2d step_a(base_a.x() * p, -base_a.y() * p);
    const Eigen::Vector2d step_b(c.lens_base_x.x() * p, -c.lens_base_x.y() * p);
    std::array<int, 3> pattern_of_id{-1, -1, -1};
    for (const auto& t : c.lens_types) {
        const Eigen::Vector2d at = origin + rotate(step_a * t.offset_lens.x() + step_b * t.offset_lens.y());
        int i = 0, j = 0;
        if (!g.nearest_lens(at, i, j) || (g.micro_image_center_px(i, j) - at).norm() > 0.05 * p) {
            return R::error(who + "lens type " + std::to_string(t.id) + " offset (" + fmt(t.offset_lens.x()) +
                            ", " + fmt(t.offset_lens.y()) + ") is not a lens grid position");
        }
        pattern_of_id[static_cast<size_t>(t.id)] = g.lens_type(i, j);
    }
    if (pattern_of_id[0] == pattern_of_id[1] || pattern_of_id[1] == pattern_of_id[2] ||
        pattern_of_id[0] == pattern_of_id[2]) {
        return R::error(who +
                        "the lens type offsets do not name three different lenses of the three-type pattern");
    }
    if (c.sub_grid_base.norm() > 0) {
        int i = 0, j = 0, i1 = 0, j1 = 0;
        const Eigen::Vector2d at =
            origin + rotate(Eigen::Vector2d(c.sub_grid_base.x(), -c.sub_grid_base.y()) * p);
        if (!g.nearest_lens(origin, i, j) || !g.nearest_lens(at, i1, j1) ||
            (g.micro_image_center_px(i1, j1) - at).norm() > 0.05 * p ||
            g.lens_type(i, j) != g.lens_type(i1, j1)) {
            return R::error(who + "sub grid base (" + fmt(c.sub_grid_base.x()) + ", " +
                            fmt(c.sub_grid_base.y()) +
                            ") does not lead to a lens of the same type; the lens type layout is not the "
                            "three-type pattern");
        }
    }

    msg::PlenopticDescription d = describe_plenoptic_geometry(g, o.camera);
    for (const auto& t : c.lens_types) {
        msg::MicroLensType m;
        m.type_index(static_cast<uint32_t>(pattern_of_id[static_cast<size_t>(t.id)]));
        m.focal_length_mm(0.0);  // not in the XML (nor used by the depth service)
        m.virtual_depth_min(t.virtual_depth_min);
        m.virtual_depth_max(t.virtual_depth_max);
        d.lens_types().push_back(m);
    }
    auto& m = d.metric();
    if (optics) {
        double z0 = o.valid_z_min_mm, z1 = o.valid_z_max_mm;
        if (!(z1 > z0)) {
            // The thin-lens distance of the lens types' virtual-depth union (v = 100 is "far": cap it).
            const double va = c.virtual_depth_min(), vb = std::min(c.virtual_depth_max(), 20.0);
            const double za = g.z_of_virtual_depth(va), zb = g.z_of_virtual_depth(vb);
            z0 = std::min(za, zb);
            z1 = std::max(za, zb);
        }
        if (!(z0 > 0) || !(z1 > z0) || !std::isfinite(z1)) {
            return R::error(
                who +
                "the main lens options put the lens types' virtual-depth range at no positive distance");
        }
        m.valid_z_min_mm(z0);
        m.valid_z_max_mm(z1);
    } else {
        m.kind("none");
        m.alpha(0.0);
        m.beta(0.0);
        m.gamma(0.0);
        m.valid_z_min_mm(0.0);
        m.valid_z_max_mm(1.0);
    }
    return R(std::move(d));
}

}  // namespace nirtrack::calibration
