// ViSP vpDot2 as the seed paper used it, behind a plain interface: ViSP 3.5's
// headers do not compile as C++20, so vpdot2_runner.cpp is built as C++17.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

struct VpDot2Point {
    double u = 0, v = 0;
    bool ok = false;
};

class VpDot2Runner {
public:
    VpDot2Runner();
    ~VpDot2Runner();
    // One dot per click (u, v), on the first frame: gray 100..255, size
    // precision 0.1, ellipsoid shape test (moments on).
    void init(const uint8_t* image, int width, int height, const std::vector<VpDot2Point>& clicks);
    // Tracks every dot; a lost dot is searched in a 5w x 5h box around its
    // last centre (the paper) and the first candidate taken.
    std::vector<VpDot2Point> track(const uint8_t* image, int width, int height);

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};
