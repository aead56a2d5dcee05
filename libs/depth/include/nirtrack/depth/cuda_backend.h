// The CUDA backend of the depth service: the same per-lens kernel as the CPU
// backend (match_kernel.h), one GPU thread per lens. Built when CMake finds
// nvcc (NIRTRACK_HAVE_CUDA); without it, or without a device at run time,
// available() says why and the service runs the CPU backend. Plain C++
// interface (no CUDA types), so the service compiles without the toolkit.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "nirtrack/depth/match_kernel.h"
#include "nirtrack/depth/virtual_depth.h"

namespace nirtrack::depth::cuda {

// True if this build has the CUDA backend and a CUDA device can be used;
// otherwise false and `why` says what is missing.
bool available(std::string* why = nullptr);
// Device name and compute capability (empty if none).
std::string device_name();

// Keeps device buffers between frames (re-allocated when sizes grow).
class Matcher {
public:
    Matcher();
    ~Matcher();
    Matcher(const Matcher&) = delete;
    Matcher& operator=(const Matcher&) = delete;
    // Runs the kernel over every lens of `tables`. The lens table (it holds
    // the selection) is uploaded every call, the neighbour table only when
    // `neighbours_changed` (a new grid).
    // Returns false with `error` set on a CUDA error (the caller falls back).
    bool run(const PreparedImage& image, const MatchTables& tables, const kernel::Config& c,
             bool neighbours_changed, std::vector<kernel::Output>& out, std::string& error);
    // Kernel time of the last run (ms, from CUDA events), and the upload +
    // download time around it.
    double last_kernel_ms() const;
    double last_total_ms() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace nirtrack::depth::cuda
