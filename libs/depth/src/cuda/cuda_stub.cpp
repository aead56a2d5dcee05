// The CUDA backend's interface in a build without nvcc: never available.
#include "nirtrack/depth/cuda_backend.h"

namespace nirtrack::depth::cuda {

bool available(std::string* why) {
    if (why) *why = "this build has no CUDA backend (nvcc was not found when it was configured)";
    return false;
}
std::string device_name() {
    return {};
}

struct Matcher::Impl {};
Matcher::Matcher() = default;
Matcher::~Matcher() = default;
bool Matcher::run(const PreparedImage&, const MatchTables&, const kernel::Config&, bool,
                  std::vector<kernel::Output>&, std::string& error) {
    error = "no CUDA backend in this build";
    return false;
}
double Matcher::last_kernel_ms() const {
    return 0;
}
double Matcher::last_total_ms() const {
    return 0;
}

}  // namespace nirtrack::depth::cuda
