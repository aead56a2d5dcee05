#include "nirtrack/calibration/calibration_files.h"

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>
#include <sstream>

#include "nirtrack/common/text_file.h"
#include "nirtrack/geometry/msg_conversions.h"

namespace nirtrack::calibration {

namespace {
bool finite(double v) {
    return std::isfinite(v);
}

Status atomic_write(const std::string& path, const std::function<void(cv::FileStorage&)>& body) {
    const std::filesystem::path p(path);
    std::error_code ec;
    if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path(), ec);
    const std::string tmp = path + ".tmp.yaml";
    try {
        cv::FileStorage fs(tmp, cv::FileStorage::WRITE);
        if (!fs.isOpened()) return Status::error("cannot write " + tmp);
        body(fs);
        fs.release();
    } catch (const cv::Exception& e) {
        return Status::error("cannot write " + path + ": " + e.what());
    }
    std::filesystem::rename(tmp, path, ec);
    if (ec) return Status::error("cannot rename " + tmp + " to " + path + ": " + ec.message());
    return Status::ok();
}

Result<cv::FileStorage> open(const std::string& path) {
    if (!std::filesystem::is_regular_file(path))
        return Result<cv::FileStorage>(Status::error(path + ": no such file"));
    try {
        cv::FileStorage fs(path, cv::FileStorage::READ | cv::FileStorage::FORMAT_YAML);
        if (!fs.isOpened()) return Result<cv::FileStorage>(Status::error(path + ": not an OpenCV YAML file"));
        return Result<cv::FileStorage>(std::move(fs));
    } catch (const cv::Exception& e) {
        return Result<cv::FileStorage>(Status::error(path + ": cannot parse: " + std::string(e.err)));
    }
}

int64_t parse_stamp(const cv::FileNode& n) {
    if (n.empty()) return 0;
    if (n.isString()) {
        try {
            return std::stoll(static_cast<std::string>(n));
        } catch (...) {
            return 0;
        }
    }
    return static_cast<int64_t>(static_cast<double>(n));
}
}  // namespace

Status validate(const msg::CameraCalibration& c) {
    const std::string who = "calibration of camera '" + c.camera().to_string() + "'";
    if (c.camera().size() == 0) return Status::error("camera calibration without a camera name");
    if (c.width_px() == 0 || c.height_px() == 0) return Status::error(who + ": resolution is 0");
    for (double v : {c.fx_px(), c.fy_px(), c.cx_px(), c.cy_px(), c.skew(), c.reprojection_rms_px()}) {
        if (!finite(v)) return Status::error(who + ": NaN or infinite intrinsics");
    }
    if (c.fx_px() <= 0 || c.fy_px() <= 0) return Status::error(who + ": focal lengths must be > 0");
    if (c.cx_px() < 0 || c.cy_px() < 0 || c.cx_px() >= c.width_px() || c.cy_px() >= c.height_px()) {
        return Status::error(who + ": principal point (" + std::to_string(c.cx_px()) + ", " +
                             std::to_string(c.cy_px()) + ") outside the " + std::to_string(c.width_px()) +
                             "x" + std::to_string(c.height_px()) + " image");
    }
    if (!c.distortion().empty()) {
        if (c.distortion_model() != "plumb_bob") {
            return Status::error(who + ": distortion model '" + c.distortion_model().to_string() +
                                 "' (only plumb_bob)");
        }
        if (c.distortion().size() != 5) return Status::error(who + ": plumb_bob needs 5 coefficients");
        for (double v : c.distortion()) {
            if (!finite(v)) return Status::error(who + ": NaN or infinite distortion");
        }
    }
    return Status::ok();
}

Status validate(const msg::Registration& r) {
    const std::string who = "registration '" + r.name().to_string() + "'";
    if (r.name().size() == 0) return Status::error("registration without a name");
    const auto& t = r.transform();
    if (t.parent_frame().size() == 0 || t.child_frame().size() == 0)
        return Status::error(who + ": frames not named");
    const auto& q = t.rotation();
    const auto& p = t.translation_mm();
    for (double v : {q.x(), q.y(), q.z(), q.w(), p.x(), p.y(), p.z()}) {
        if (!finite(v)) return Status::error(who + ": NaN or infinite transform");
    }
    const double norm = std::sqrt(q.x() * q.x() + q.y() * q.y() + q.z() * q.z() + q.w() * q.w());
    if (std::abs(norm - 1.0) > 1e-6) {
        return Status::error(who + ": rotation quaternion has norm " + std::to_string(norm) + " (must be 1)");
    }
    return Status::ok();
}

Status write_camera_calibration(const std::string& path, const msg::CameraCalibration& c) {
    if (Status st = validate(c); !st) return st;
    return atomic_write(path, [&](cv::FileStorage& fs) {
        fs << "camera" << c.camera().to_string();
        fs << "width_px" << static_cast<int>(c.width_px()) << "height_px" << static_cast<int>(c.height_px());
        const cv::Matx33d k(c.fx_px(), c.skew(), c.cx_px(), 0, c.fy_px(), c.cy_px(), 0, 0, 1);
        fs << "camera_matrix" << cv::Mat(k);
        fs << "distortion_model"
           << (c.distortion().empty() ? std::string("none") : c.distortion_model().to_string());
        cv::Mat d(1, static_cast<int>(c.distortion().size()), CV_64F);
        for (size_t i = 0; i < c.distortion().size(); ++i)
            d.at<double>(0, static_cast<int>(i)) = c.distortion()[i];
        fs << "distortion_coefficients" << d;
        fs << "reprojection_rms_px" << c.reprojection_rms_px();
        fs << "view_count" << static_cast<int>(c.view_count());
        fs << "version" << c.version().to_string();
        fs << "stamp_ns" << std::to_string(c.header().stamp_ns());
    });
}

Result<msg::CameraCalibration> read_camera_calibration(const std::string& path) {
    using R = Result<msg::CameraCalibration>;
    auto fs = open(path);
    if (!fs) return R(fs.status());
    try {
        msg::CameraCalibration c;
        const cv::FileNode root = fs->root();
        for (const char* key : {"camera", "width_px", "height_px", "camera_matrix"}) {
            if (root[key].empty()) return R(Status::error(path + ": missing '" + key + "'"));
        }
        c.camera(static_cast<std::string>(root["camera"]));
        c.header().frame_id(c.camera().to_string());
        c.width_px(static_cast<uint32_t>(static_cast<int>(root["width_px"])));
        c.height_px(static_cast<uint32_t>(static_cast<int>(root["height_px"])));
        cv::Mat k;
        root["camera_matrix"] >> k;
        if (k.rows != 3 || k.cols != 3) return R(Status::error(path + ": camera_matrix must be 3x3"));
        k.convertTo(k, CV_64F);
        c.fx_px(k.at<double>(0, 0));
        c.fy_px(k.at<double>(1, 1));
        c.cx_px(k.at<double>(0, 2));
        c.cy_px(k.at<double>(1, 2));
        c.skew(k.at<double>(0, 1));
        std::string model = root["distortion_model"].empty()
                                ? "plumb_bob"
                                : static_cast<std::string>(root["distortion_model"]);
        cv::Mat d;
        if (!root["distortion_coefficients"].empty()) root["distortion_coefficients"] >> d;
        if (!d.empty()) {
            d.convertTo(d, CV_64F);
            d = d.reshape(1, 1);
            for (int i = 0; i < d.cols; ++i) c.distortion().push_back(d.at<double>(0, i));
        }
        c.distortion_model(model == "none" ? std::string("plumb_bob") : model);
        c.reprojection_rms_px(
            root["reprojection_rms_px"].empty() ? 0.0 : static_cast<double>(root["reprojection_rms_px"]));
        c.view_count(
            root["view_count"].empty() ? 0u : static_cast<uint32_t>(static_cast<int>(root["view_count"])));
        c.version(root["version"].empty() ? std::filesystem::path(path).filename().string()
                                          : static_cast<std::string>(root["version"]));
        c.header().stamp_ns(parse_stamp(root["stamp_ns"]));
        if (Status st = validate(c); !st) return R(Status::error(path + ": " + st.message()));
        return R(std::move(c));
    } catch (const cv::Exception& e) {
        return R(Status::error(path + ": " + std::string(e.err)));
    }
}

Status write_registration(const std::string& path, const msg::Registration& r) {
    if (Status st = validate(r); !st) return st;
    return atomic_write(path, [&](cv::FileStorage& fs) {
        fs << "name" << r.name().to_string();
        fs << "parent_frame" << r.transform().parent_frame().to_string();
        fs << "child_frame" << r.transform().child_frame().to_string();
        const Eigen::Matrix4d m = geometry::from_msg(r.transform()).matrix();
        cv::Mat t(4, 4, CV_64F);
        for (int i = 0; i < 4; ++i) {
            for (int j = 0; j < 4; ++j) t.at<double>(i, j) = m(i, j);
        }
        fs << "transform" << t;
        fs << "residual_rms_mm" << r.residual_rms_mm() << "residual_rms_rad" << r.residual_rms_rad();
        fs << "view_count" << static_cast<int>(r.view_count());
        fs << "version" << r.version().to_string();
        fs << "stamp_ns" << std::to_string(r.header().stamp_ns());
    });
}

Result<msg::Registration> read_registration(const std::string& path) {
    using R = Result<msg::Registration>;
    auto fs = open(path);
    if (!fs) return R(fs.status());
    try {
        const cv::FileNode root = fs->root();
        for (const char* key : {"name", "parent_frame", "child_frame", "transform"}) {
            if (root[key].empty()) return R(Status::error(path + ": missing '" + key + "'"));
        }
        cv::Mat t;
        root["transform"] >> t;
        if (t.rows != 4 || t.cols != 4) return R(Status::error(path + ": transform must be 4x4"));
        t.convertTo(t, CV_64F);
        Eigen::Matrix4d m;
        for (int i = 0; i < 4; ++i) {
            for (int j = 0; j < 4; ++j) m(i, j) = t.at<double>(i, j);
        }
        if (!m.allFinite()) return R(Status::error(path + ": transform has NaN or infinite entries"));
        const Eigen::Matrix3d rot = m.topLeftCorner<3, 3>();
        const double ortho = (rot.transpose() * rot - Eigen::Matrix3d::Identity()).norm();
        if (ortho > 1e-6) {
            return R(Status::error(
                path + ": rotation is not orthonormal (|R^T R - I| = " + std::to_string(ortho) + ")"));
        }
        if (rot.determinant() < 0) return R(Status::error(path + ": rotation is a reflection (det < 0)"));
        if ((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9) {
            return R(Status::error(path + ": last row of transform must be 0 0 0 1"));
        }
        Eigen::Isometry3d iso = Eigen::Isometry3d::Identity();
        iso.linear() = rot;
        iso.translation() = m.topRightCorner<3, 1>();
        msg::Registration r;
        r.name(static_cast<std::string>(root["name"]));
        r.transform(geometry::to_msg(iso, static_cast<std::string>(root["parent_frame"]),
                                     static_cast<std::string>(root["child_frame"])));
        r.header().frame_id(r.transform().parent_frame().to_string());
        r.residual_rms_mm(root["residual_rms_mm"].empty() ? 0.0
                                                          : static_cast<double>(root["residual_rms_mm"]));
        r.residual_rms_rad(root["residual_rms_rad"].empty() ? 0.0
                                                            : static_cast<double>(root["residual_rms_rad"]));
        r.view_count(
            root["view_count"].empty() ? 0u : static_cast<uint32_t>(static_cast<int>(root["view_count"])));
        r.version(root["version"].empty() ? std::filesystem::path(path).filename().string()
                                          : static_cast<std::string>(root["version"]));
        r.header().stamp_ns(parse_stamp(root["stamp_ns"]));
        if (Status st = validate(r); !st) return R(Status::error(path + ": " + st.message()));
        return R(std::move(r));
    } catch (const cv::Exception& e) {
        return R(Status::error(path + ": " + std::string(e.err)));
    }
}

Status write_camera_info(const std::string& path, const msg::CameraCalibration& c) {
    if (Status st = validate(c); !st) return st;
    std::ostringstream o;
    o.precision(12);
    auto list = [&](std::initializer_list<double> v) {
        o << "[";
        bool first = true;
        for (double x : v) {
            o << (first ? "" : ", ") << x;
            first = false;
        }
        o << "]\n";
    };
    o << "# ROS camera_info (written by nirtrack; version " << c.version().to_string() << ")\n";
    o << "image_width: " << c.width_px() << "\nimage_height: " << c.height_px() << "\n";
    o << "camera_name: " << c.camera().to_string() << "\n";
    o << "camera_matrix:\n  rows: 3\n  cols: 3\n  data: ";
    list({c.fx_px(), c.skew(), c.cx_px(), 0, c.fy_px(), c.cy_px(), 0, 0, 1});
    o << "distortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: ";
    const auto& d = c.distortion();
    if (d.size() == 5) {
        list({d[0], d[1], d[2], d[3], d[4]});
    } else {
        list({0, 0, 0, 0, 0});
    }
    o << "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: ";
    list({1, 0, 0, 0, 1, 0, 0, 0, 1});
    o << "projection_matrix:\n  rows: 3\n  cols: 4\n  data: ";
    list({c.fx_px(), c.skew(), c.cx_px(), 0, 0, c.fy_px(), c.cy_px(), 0, 0, 0, 1, 0});
    return write_text_file(path, o.str());
}

Result<msg::CameraCalibration> read_camera_info(const std::string& path) {
    using R = Result<msg::CameraCalibration>;
    try {
        const YAML::Node n = YAML::LoadFile(path);
        for (const char* key : {"image_width", "image_height", "camera_matrix"}) {
            if (!n[key]) return R(Status::error(path + ": missing '" + key + "'"));
        }
        const auto k = n["camera_matrix"]["data"].as<std::vector<double>>();
        if (k.size() != 9) return R(Status::error(path + ": camera_matrix.data must have 9 numbers"));
        msg::CameraCalibration c;
        c.camera(n["camera_name"] ? n["camera_name"].as<std::string>()
                                  : std::filesystem::path(path).stem().string());
        c.header().frame_id(c.camera().to_string());
        c.width_px(n["image_width"].as<uint32_t>());
        c.height_px(n["image_height"].as<uint32_t>());
        c.fx_px(k[0]);
        c.skew(k[1]);
        c.cx_px(k[2]);
        c.fy_px(k[4]);
        c.cy_px(k[5]);
        c.distortion_model(n["distortion_model"] ? n["distortion_model"].as<std::string>()
                                                 : std::string("plumb_bob"));
        if (n["distortion_coefficients"] && n["distortion_coefficients"]["data"]) {
            for (double v : n["distortion_coefficients"]["data"].as<std::vector<double>>())
                c.distortion().push_back(v);
        }
        c.version(std::filesystem::path(path).filename().string());
        if (Status st = validate(c); !st) return R(Status::error(path + ": " + st.message()));
        return R(std::move(c));
    } catch (const std::exception& e) {
        return R(Status::error(path + ": not a camera_info YAML: " + e.what()));
    }
}

Result<CalibrationFile> read_calibration_file(const std::string& path) {
    using R = Result<CalibrationFile>;
    {
        std::ifstream f(path);
        std::string first;
        if (f && std::getline(f, first) && first.rfind("%YAML", 0) != 0) {
            auto c = read_camera_info(path);
            if (!c) return R(c.status());
            CalibrationFile out;
            out.is_camera = true;
            out.camera = std::move(*c);
            return R(std::move(out));
        }
    }
    auto fs = open(path);
    if (!fs) return R(fs.status());
    const bool camera = !fs->root()["camera_matrix"].empty();
    const bool registration = !fs->root()["transform"].empty();
    fs->release();
    CalibrationFile f;
    if (camera) {
        auto c = read_camera_calibration(path);
        if (!c) return R(c.status());
        f.is_camera = true;
        f.camera = std::move(*c);
    } else if (registration) {
        auto r = read_registration(path);
        if (!r) return R(r.status());
        f.registration = std::move(*r);
    } else {
        return R(Status::error(
            path + ": neither a camera calibration (camera_matrix) nor a registration (transform)"));
    }
    return R(std::move(f));
}

geometry::PinholeCamera to_pinhole(const msg::CameraCalibration& c) {
    geometry::PinholeCamera cam;
    cam.width_px = static_cast<int>(c.width_px());
    cam.height_px = static_cast<int>(c.height_px());
    cam.fx_px = c.fx_px();
    cam.fy_px = c.fy_px();
    cam.cx_px = c.cx_px();
    cam.cy_px = c.cy_px();
    if (c.distortion().size() == 5) {
        cam.k1 = c.distortion()[0];
        cam.k2 = c.distortion()[1];
        cam.p1 = c.distortion()[2];
        cam.p2 = c.distortion()[3];
        cam.k3 = c.distortion()[4];
    }
    return cam;
}

}  // namespace nirtrack::calibration
