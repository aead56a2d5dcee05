// CUDA backend of the depth service: match_kernel.h's match_lens, one thread
// per lens, on the prepared image in device memory. Compiled by nvcc only.
#include <cuda_runtime.h>

#include <cstdio>

#include "nirtrack/depth/cuda_backend.h"

namespace nirtrack::depth::cuda {

namespace {

__global__ void match_kernel(kernel::Image img, const kernel::LensEntry* lenses,
                             const kernel::NeighbourEntry* neighbours, kernel::Config c, int n,
                             kernel::Output* out) {
    const int k = blockIdx.x * blockDim.x + threadIdx.x;
    if (k >= n) return;
    out[k] = kernel::match_lens(img, lenses, neighbours, c, k);
}

std::string describe(cudaError_t e, const char* what) {
    return std::string(what) + ": " + cudaGetErrorName(e) + " (" + cudaGetErrorString(e) + ")";
}

// Grows a device buffer to hold `bytes`.
bool reserve(void** ptr, size_t* capacity, size_t bytes, std::string& error) {
    if (*capacity >= bytes && *ptr) return true;
    if (*ptr) cudaFree(*ptr);
    *ptr = nullptr;
    *capacity = 0;
    const cudaError_t e = cudaMalloc(ptr, bytes);
    if (e != cudaSuccess) {
        error = describe(e, "cudaMalloc");
        return false;
    }
    *capacity = bytes;
    return true;
}

}  // namespace

bool available(std::string* why) {
    int count = 0;
    const cudaError_t e = cudaGetDeviceCount(&count);
    if (e != cudaSuccess) {
        if (why) *why = describe(e, "no usable CUDA device");
        return false;
    }
    if (count == 0) {
        if (why) *why = "no CUDA device";
        return false;
    }
    return true;
}

std::string device_name() {
    int dev = 0;
    cudaDeviceProp p{};
    if (cudaGetDevice(&dev) != cudaSuccess || cudaGetDeviceProperties(&p, dev) != cudaSuccess) return {};
    char buf[320];
    std::snprintf(buf, sizeof buf, "%s (compute %d.%d, %zu MiB)", p.name, p.major, p.minor,
                  static_cast<size_t>(p.totalGlobalMem >> 20));
    return buf;
}

struct Matcher::Impl {
    void* image = nullptr;
    size_t image_cap = 0;
    void* noise = nullptr;  // the prepared image's noise variance (with a noise model)
    size_t noise_cap = 0;
    void* lenses = nullptr;
    size_t lenses_cap = 0;
    void* neighbours = nullptr;
    size_t neighbours_cap = 0;
    void* out = nullptr;
    size_t out_cap = 0;
    cudaStream_t stream = nullptr;
    cudaEvent_t start = nullptr, before = nullptr, after = nullptr, end = nullptr;
    double kernel_ms = 0, total_ms = 0;
    ~Impl() {
        for (void* p : {image, noise, lenses, neighbours, out}) {
            if (p) cudaFree(p);
        }
        for (cudaEvent_t ev : {start, before, after, end}) {
            if (ev) cudaEventDestroy(ev);
        }
        if (stream) cudaStreamDestroy(stream);
    }
};

Matcher::Matcher() : impl_(std::make_unique<Impl>()) {}
Matcher::~Matcher() = default;
double Matcher::last_kernel_ms() const {
    return impl_->kernel_ms;
}
double Matcher::last_total_ms() const {
    return impl_->total_ms;
}

bool Matcher::run(const PreparedImage& image, const MatchTables& tables, const kernel::Config& c,
                  bool neighbours_changed, std::vector<kernel::Output>& out, std::string& error) {
    Impl& m = *impl_;
    cudaError_t e;
    if (!m.stream) {
        if ((e = cudaStreamCreate(&m.stream)) != cudaSuccess)
            return error = describe(e, "cudaStreamCreate"), false;
        for (cudaEvent_t* ev : {&m.start, &m.before, &m.after, &m.end}) {
            if ((e = cudaEventCreate(ev)) != cudaSuccess)
                return error = describe(e, "cudaEventCreate"), false;
        }
    }
    const size_t n = tables.lenses.size();
    const size_t image_bytes = image.data.size() * sizeof(float);
    if (!reserve(&m.image, &m.image_cap, image_bytes, error)) return false;
    const bool with_noise = !image.noise.empty();
    if (with_noise && !reserve(&m.noise, &m.noise_cap, image.noise.size() * sizeof(float), error))
        return false;
    if (!reserve(&m.lenses, &m.lenses_cap, n * sizeof(kernel::LensEntry) + 1, error)) return false;
    if ((e = cudaMemcpyAsync(m.lenses, tables.lenses.data(), n * sizeof(kernel::LensEntry),
                             cudaMemcpyHostToDevice, m.stream)) != cudaSuccess) {
        return error = describe(e, "upload of the lens table"), false;
    }
    if (neighbours_changed || !m.neighbours) {
        const size_t bytes = tables.neighbours.size() * sizeof(kernel::NeighbourEntry);
        if (!reserve(&m.neighbours, &m.neighbours_cap, bytes + 1, error)) return false;
        if ((e = cudaMemcpyAsync(m.neighbours, tables.neighbours.data(), bytes, cudaMemcpyHostToDevice,
                                 m.stream)) != cudaSuccess) {
            return error = describe(e, "upload of the neighbour table"), false;
        }
    }
    if (!reserve(&m.out, &m.out_cap, n * sizeof(kernel::Output) + 1, error)) return false;
    cudaEventRecord(m.start, m.stream);
    if ((e = cudaMemcpyAsync(m.image, image.data.data(), image_bytes, cudaMemcpyHostToDevice, m.stream)) !=
        cudaSuccess) {
        return error = describe(e, "upload of the prepared image"), false;
    }
    if (with_noise && (e = cudaMemcpyAsync(m.noise, image.noise.data(), image.noise.size() * sizeof(float),
                                           cudaMemcpyHostToDevice, m.stream)) != cudaSuccess) {
        return error = describe(e, "upload of the noise image"), false;
    }
    cudaEventRecord(m.before, m.stream);
    const kernel::Image img{static_cast<const float*>(m.image), image.width, image.height,
                            with_noise ? static_cast<const float*>(m.noise) : nullptr};
    constexpr int kBlock = 128;
    const int blocks = static_cast<int>((n + kBlock - 1) / kBlock);
    if (n > 0) {
        match_kernel<<<blocks, kBlock, 0, m.stream>>>(
            img, static_cast<const kernel::LensEntry*>(m.lenses),
            static_cast<const kernel::NeighbourEntry*>(m.neighbours), c, static_cast<int>(n),
            static_cast<kernel::Output*>(m.out));
        if ((e = cudaGetLastError()) != cudaSuccess) return error = describe(e, "kernel launch"), false;
    }
    cudaEventRecord(m.after, m.stream);
    out.resize(n);
    if ((e = cudaMemcpyAsync(out.data(), m.out, n * sizeof(kernel::Output), cudaMemcpyDeviceToHost,
                             m.stream)) != cudaSuccess) {
        return error = describe(e, "download of the results"), false;
    }
    cudaEventRecord(m.end, m.stream);
    if ((e = cudaStreamSynchronize(m.stream)) != cudaSuccess) return error = describe(e, "kernel"), false;
    float k_ms = 0, t_ms = 0;
    cudaEventElapsedTime(&k_ms, m.before, m.after);
    cudaEventElapsedTime(&t_ms, m.start, m.end);
    m.kernel_ms = k_ms;
    m.total_ms = t_ms;
    return true;
}

}  // namespace nirtrack::depth::cuda
