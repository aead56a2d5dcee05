#include "vpdot2_runner.h"

#include <visp3/blob/vpDot2.h>
#include <visp3/core/vpImage.h>

#include <algorithm>
#include <list>

struct VpDot2Runner::Impl {
    std::vector<vpDot2> dots;
};

VpDot2Runner::VpDot2Runner() : impl_(new Impl) {}
VpDot2Runner::~VpDot2Runner() = default;

void VpDot2Runner::init(const uint8_t* image, int width, int height, const std::vector<VpDot2Point>& clicks) {
    vpImage<unsigned char> I(const_cast<unsigned char*>(image), static_cast<unsigned>(height),
                             static_cast<unsigned>(width), false);
    impl_->dots.assign(clicks.size(), vpDot2());
    for (size_t k = 0; k < clicks.size(); ++k) {
        vpDot2& d = impl_->dots[k];
        d.setGrayLevelMin(100);
        d.setGrayLevelMax(255);
        d.setSizePrecision(0.1);
        d.setComputeMoments(true);
        d.initTracking(I, vpImagePoint(clicks[k].v, clicks[k].u));
    }
}

std::vector<VpDot2Point> VpDot2Runner::track(const uint8_t* image, int width, int height) {
    vpImage<unsigned char> I(const_cast<unsigned char*>(image), static_cast<unsigned>(height),
                             static_cast<unsigned>(width), false);
    std::vector<VpDot2Point> out(impl_->dots.size());
    for (size_t k = 0; k < impl_->dots.size(); ++k) {
        vpDot2& d = impl_->dots[k];
        bool ok = true;
        try {
            d.track(I);
        } catch (...) {
            ok = false;
            const vpImagePoint c = d.getCog();
            const double w = std::max(20.0, 5.0 * d.getWidth()), h = std::max(20.0, 5.0 * d.getHeight());
            std::list<vpDot2> found;
            try {
                d.searchDotsInArea(I, static_cast<int>(c.get_u() - w / 2),
                                   static_cast<int>(c.get_v() - h / 2), static_cast<unsigned>(w),
                                   static_cast<unsigned>(h), found);
            } catch (...) {
            }
            if (!found.empty()) {
                d = found.front();
                ok = true;
            }
        }
        out[k].u = d.getCog().get_u();
        out[k].v = d.getCog().get_v();
        out[k].ok = ok;
    }
    return out;
}
