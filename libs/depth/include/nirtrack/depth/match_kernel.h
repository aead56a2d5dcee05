// The per-lens matching kernel of the depth service, shared by the CPU and
// the CUDA backends (the same source compiles as host code and as device
// code, so both give the same result up to floating-point contraction).
// Plain data in, plain data out: no Eigen, no std containers.
//
// Input is the *prepared* image: the raw frame divided by the micro-image
// vignetting inside each micro-image disc (0 outside), as float. A pixel x of
// lens L is seen at x + b (1 - w) in neighbour N (b = lens-centre baseline,
// w = 1/v; virtual_depth.h), so for one (neighbour, w) every reference pixel is
// looked up at the same sub-pixel offset: the bilinear weights are constant
// and each image row of the overlap is one contiguous run (vectorisable).
#pragma once

#include <math.h>

#if defined(__CUDACC__)
#define NIRTRACK_HD __host__ __device__
#else
#define NIRTRACK_HD
#endif

namespace nirtrack::depth::kernel {

struct Image {
    const float* data = nullptr;
    int width = 0, height = 0;  // row stride = width
    // Optional, same layout: the noise variance of each prepared pixel
    // (after the presmoothing); nullptr: the cost is not noise-corrected.
    const float* noise = nullptr;
};

struct LensEntry {
    float cx = 0, cy = 0;     // micro-image centre, sensor px
    int first_neighbour = 0;  // into the neighbour table
    int neighbour_count = 0;
    int first_ring_count = 0;  // the first neighbours that are one pitch away (the coarse sweep's)
    int selected = 1;          // 0: skipped (targeted mode)
};

struct NeighbourEntry {
    int lens = 0;          // index into the lens table
    float bx = 0, by = 0;  // lens centre of the neighbour minus this lens's, sensor px
};

struct Config {
    float w_min = 0, w_max = 1;  // inverse virtual depth range
    int coarse = 16;             // samples of the coarse sweep (<= kMaxCoarse)
    int fine = 4;                // samples on each side of the coarse minimum (<= kMaxFine)
    int coarse_first_ring = 1;   // 1: the coarse sweep matches the first ring only (faster)
    float radius = 4;            // disc radius used in every micro-image, px
    float min_texture = 2.5f;    // standard deviation of the reference disc
    float min_confidence = 0.15f;
    int min_overlap = 10;  // pixels a neighbour must share
    int fixed_support =
        1;  // 1: the fine sweep sums each neighbour over one pixel set (its overlap at both ends)
    int edge =
        1;  // 1: the coarse sweep has one sample beyond each end; only refined estimates outside are dropped
    // The presmoothing kernel k's noise gain per axis, A = sum k^2 and
    // C = sum k(i) k(i+1): a bilinear lookup at fraction f of the prepared
    // image has A - 2 f (1 - f) (A - C) of the pixel noise (with Image::noise).
    float noise_a = 1, noise_c = 0;
};

struct Output {
    float v = 0;  // virtual depth, NaN if invalid
    float confidence = 0;
    float texture = 0;
    int neighbours_used = 0;
};

constexpr int kMaxCoarse = 64;
constexpr int kMaxFine = 8;

// Sums of centred values over the overlap of L's disc and N's disc shifted by
// (tx, ty) = b (1 - w); a and b are centred by `mean` (L's mean) so float
// sums keep their precision.
struct PairSums {
    float n = 0, a = 0, b = 0, aa = 0, bb = 0, ab = 0;
    float noise_a = 0,
          noise_b = 0;  // sums of Image::noise at L's pixels and at N's (nearest) ones; 0 without
};

// The pixels summed ("support"): those of L's disc that N's disc covers at
// both shifts (ux0, uy0) and (ux1, uy1) -- and so at every shift between them
// (discs are convex). With both equal to (tx, ty): the overlap at the shift
// itself. A fixed support over a sweep keeps the window, and with it the
// cost's noise floor, the same at every sample of the sweep (docs/depth.md).
NIRTRACK_HD inline PairSums pair_sums_support(const Image& img, float lx, float ly, float nx, float ny,
                                              float tx, float ty, float ux0, float uy0, float ux1, float uy1,
                                              float r, float mean) {
    PairSums s;
    const float fix = floorf(tx), fiy = floorf(ty);
    const int ix = static_cast<int>(fix), iy = static_cast<int>(fiy);
    const float fx = tx - fix, fy = ty - fiy;
    const float w00 = (1 - fx) * (1 - fy), w10 = fx * (1 - fy), w01 = (1 - fx) * fy, w11 = fx * fy;
    const float r2 = r * r;
    int y0 = static_cast<int>(ceilf(ly - r)), y1 = static_cast<int>(floorf(ly + r));
    if (y0 + iy < 0) y0 = -iy;
    if (y1 + iy + 1 > img.height - 1) y1 = img.height - 2 - iy;
    if (y0 < 0) y0 = 0;
    if (y1 > img.height - 1) y1 = img.height - 1;
    const bool fixed = ux0 != tx || uy0 != ty || ux1 != tx || uy1 != ty;
    for (int y = y0; y <= y1; ++y) {
        const float dy = static_cast<float>(y) - ly;
        const float h2 = r2 - dy * dy;
        if (h2 < 0) continue;
        const float h = sqrtf(h2);
        int xa = static_cast<int>(ceilf(lx - h)), xb = static_cast<int>(floorf(lx + h));
        // N's disc at each support shift (the one shift when not fixed).
        bool empty = false;
        for (int k = 0; k < (fixed ? 2 : 1); ++k) {
            const float ux = fixed ? (k ? ux1 : ux0) : tx, uy = fixed ? (k ? uy1 : uy0) : ty;
            const float dyt = static_cast<float>(y) + uy - ny;
            const float ht2 = r2 - dyt * dyt;
            if (ht2 < 0) {
                empty = true;
                break;
            }
            const float ht = sqrtf(ht2);
            const int ta = static_cast<int>(ceilf(nx - ux - ht)), tb = static_cast<int>(floorf(nx - ux + ht));
            if (ta > xa) xa = ta;
            if (tb < xb) xb = tb;
        }
        if (empty) continue;
        if (xa < 0) xa = 0;
        if (xa + ix < 0) xa = -ix;
        if (xb > img.width - 1) xb = img.width - 1;
        if (xb + ix + 1 > img.width - 1) xb = img.width - 2 - ix;
        if (xb < xa) continue;
        const float* ref = img.data + static_cast<long>(y) * img.width;
        const float* t0 = img.data + static_cast<long>(y + iy) * img.width + ix;
        const float* t1 = t0 + img.width;
        float sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
        if (img.noise) {
            const float* na = img.noise + static_cast<long>(y) * img.width;
            const float* nb = img.noise + static_cast<long>(y + iy) * img.width + ix;
            float sna = 0, snb = 0;
            for (int x = xa; x <= xb; ++x) {
                sna += na[x];
                snb += nb[x];
            }
            s.noise_a += sna;
            s.noise_b += snb;
        }
#if defined(NIRTRACK_OPENMP_SIMD) && !defined(__CUDA_ARCH__)
#pragma omp simd reduction(+ : sa, sb, saa, sbb, sab)
#endif
        for (int x = xa; x <= xb; ++x) {
            const float a = ref[x] - mean;
            const float b = w00 * t0[x] + w10 * t0[x + 1] + w01 * t1[x] + w11 * t1[x + 1] - mean;
            sa += a;
            sb += b;
            saa += a * a;
            sbb += b * b;
            sab += a * b;
        }
        s.n += static_cast<float>(xb - xa + 1);
        s.a += sa;
        s.b += sb;
        s.aa += saa;
        s.bb += sbb;
        s.ab += sab;
    }
    return s;
}

NIRTRACK_HD inline PairSums pair_sums(const Image& img, float lx, float ly, float nx, float ny, float tx,
                                      float ty, float r, float mean) {
    return pair_sums_support(img, lx, ly, nx, ny, tx, ty, tx, ty, tx, ty, r, mean);
}

// Overlap-weighted mean of (1 - ZNCC) over the neighbours that share at
// least `min_overlap` pixels at inverse virtual depth w; NaN if none. With
// w_lo < w_hi (the fine sweep, Config::fixed_support): each neighbour's
// support is its overlap at both ends of [w_lo, w_hi].
NIRTRACK_HD inline float cost_at(const Image& img, const LensEntry& L, const LensEntry* lenses,
                                 const NeighbourEntry* neighbours, const Config& c, float mean, float w,
                                 int* used, int count, float w_lo = 0, float w_hi = 0,
                                 bool noise_corrected = false) {
    float num = 0, den = 0;
    int u = 0;
    const float k = 1.0f - w;
    // The noise sums only where they are used.
    const Image src = noise_corrected ? img : Image{img.data, img.width, img.height, nullptr};
    for (int q = 0; q < count; ++q) {
        const NeighbourEntry& nb = neighbours[L.first_neighbour + q];
        const LensEntry& N = lenses[nb.lens];
        const float tx = nb.bx * k, ty = nb.by * k;
        // Discs of radius r whose centres are more than ~1.6 r apart share too
        // few pixels: skip without looking.
        // With a fixed support the test is on both ends of the sweep, so a
        // neighbour is in at every sample of it or at none: one switching on
        // inside the sweep would be a step in the cost curve.
        const bool fixed = w_hi > w_lo;
        const float ux0 = fixed ? nb.bx * (1.0f - w_lo) : tx, uy0 = fixed ? nb.by * (1.0f - w_lo) : ty;
        const float ux1 = fixed ? nb.bx * (1.0f - w_hi) : tx, uy1 = fixed ? nb.by * (1.0f - w_hi) : ty;
        const float sx = L.cx + ux0 - N.cx, sy = L.cy + uy0 - N.cy, sx1 = L.cx + ux1 - N.cx,
                    sy1 = L.cy + uy1 - N.cy;
        const float far2 = fmaxf(sx * sx + sy * sy, sx1 * sx1 + sy1 * sy1);
        if (far2 > 2.56f * c.radius * c.radius) continue;
        const PairSums s =
            pair_sums_support(src, L.cx, L.cy, N.cx, N.cy, tx, ty, ux0, uy0, ux1, uy1, c.radius, mean);
        if (s.n < static_cast<float>(c.min_overlap)) continue;
        float va = s.aa - s.a * s.a / s.n, vb = s.bb - s.b * s.b / s.n;
        if (va <= 1e-6f || vb <= 1e-6f) continue;
        if (src.noise) {
            // The correlation of the noise-free signals (Spearman's correction
            // for attenuation): each variance less its expected noise. The
            // neighbour's noise depends on the sub-pixel shift (the bilinear
            // lookup averages it, most at half a pixel) and its share on the
            // texture, so an uncorrected ZNCC moved with the noise (docs/depth.md).
            // The centring removes about one white-noise pixel's worth.
            const float fx = tx - floorf(tx), fy = ty - floorf(ty);
            const float d = c.noise_a - c.noise_c, a2 = c.noise_a * c.noise_a;
            const float gx = c.noise_a - 2.0f * fx * (1.0f - fx) * d,
                        gy = c.noise_a - 2.0f * fy * (1.0f - fy) * d;
            const float noise_l = s.noise_a * (1.0f - 1.0f / (s.n * a2)),
                        noise_n = s.noise_b * (gx * gy - 1.0f / s.n) / a2;
            va = fmaxf(va - noise_l, 0.2f * va);
            vb = fmaxf(vb - noise_n, 0.2f * vb);
        }
        const float ncc = (s.ab - s.a * s.b / s.n) / sqrtf(va * vb);
        num += s.n * (1.0f - ncc);
        den += s.n;
        ++u;
    }
    if (used && u > *used) *used = u;
    return den > 0 ? num / den : NAN;
}

// Virtual depth of lens `index`: texture test, coarse sweep of w = 1/v, fine
// sweep around the coarse minimum, parabola; confidence = (median - best) /
// median of the coarse costs. Invalid (NaN) without texture, at the range
// edge or below min_confidence.
NIRTRACK_HD inline Output match_lens(const Image& img, const LensEntry* lenses,
                                     const NeighbourEntry* neighbours, const Config& c, int index) {
    Output out;
    out.v = NAN;
    const LensEntry& L = lenses[index];
    if (!L.selected) return out;
    // Texture test on the reference disc.
    const float r2 = c.radius * c.radius;
    float sum = 0, sq = 0, n = 0;
    const int y0 = static_cast<int>(ceilf(L.cy - c.radius)), y1 = static_cast<int>(floorf(L.cy + c.radius));
    float first = -1;
    for (int y = y0; y <= y1; ++y) {
        const float dy = static_cast<float>(y) - L.cy;
        const float h2 = r2 - dy * dy;
        if (h2 < 0 || y < 0 || y >= img.height) continue;
        const float h = sqrtf(h2);
        int xa = static_cast<int>(ceilf(L.cx - h)), xb = static_cast<int>(floorf(L.cx + h));
        if (xa < 0) xa = 0;
        if (xb > img.width - 1) xb = img.width - 1;
        const float* row = img.data + static_cast<long>(y) * img.width;
        for (int x = xa; x <= xb; ++x) {
            if (first < 0) first = row[x];
            const float a = row[x] - first;  // shifted for precision
            sum += a;
            sq += a * a;
            n += 1;
        }
    }
    if (n < 8) return out;
    const float m = sum / n;
    const float var = sq / n - m * m;
    out.texture = sqrtf(var > 0 ? var : 0);
    if (out.texture < c.min_texture) return out;
    const float mean = first + m;

    const int coarse = c.coarse < 5 ? 5 : (c.coarse > kMaxCoarse ? kMaxCoarse : c.coarse);
    const int fine = c.fine < 1 ? 1 : (c.fine > kMaxFine ? kMaxFine : c.fine);
    const float dw = (c.w_max - c.w_min) / static_cast<float>(coarse - 1);
    float costs[kMaxCoarse + 2];
    int best = 0, valid = 0;
    bool found = false;
    float best_cost = 3.0e38f;
    int used = 0;
    const int coarse_count =
        c.coarse_first_ring && L.first_ring_count >= 3 ? L.first_ring_count : L.neighbour_count;
    // One sample beyond each end of the range (edge = 1): a minimum found on
    // the last sample inside is then refined like any other, and only an
    // estimate that ends up outside the range is dropped. Without it every
    // lens whose coarse minimum fell on the edge sample was dropped, so near
    // the range's ends the noise selected which lenses survived: a bias.
    const int s_first = c.edge ? -1 : 0, s_last = c.edge ? coarse : coarse - 1;
    for (int s = s_first; s <= s_last; ++s) {
        const float v = cost_at(img, L, lenses, neighbours, c, mean, c.w_min + dw * static_cast<float>(s),
                                nullptr, coarse_count);
        if (!(v == v)) continue;  // NaN
        costs[valid++] = v;
        if (!found || v < best_cost) {
            best_cost = v;
            best = s;
            found = true;
        }
    }
    if (!found || valid < 3) return out;
    // Median of the valid coarse costs (insertion sort: at most kMaxCoarse).
    for (int a = 1; a < valid; ++a) {
        const float key = costs[a];
        int b = a - 1;
        while (b >= 0 && costs[b] > key) {
            costs[b + 1] = costs[b];
            --b;
        }
        costs[b + 1] = key;
    }
    const float median = costs[valid / 2];
    const float coarse_best = best_cost;
    if (best == s_first || best == s_last)
        return out;  // at the (extended) range edge: outside the search range
    // The fine sweep with every neighbour (its own costs: the coarse ones
    // may have used fewer neighbours).
    float fc[2 * kMaxFine + 1];
    const float fw = dw / static_cast<float>(fine);
    const float wc = c.w_min + dw * static_cast<float>(best);
    const float lo = c.fixed_support ? wc - dw : 0.0f, hi = c.fixed_support ? wc + dw : 0.0f;
    for (int f = -fine; f <= fine; ++f) {
        fc[f + fine] = cost_at(img, L, lenses, neighbours, c, mean, wc + fw * static_cast<float>(f), &used,
                               L.neighbour_count, lo, hi, true);
    }
    // The minimum once every cost is there (comparing against a sample not
    // yet computed read an uninitialised value: the result depended on the stack).
    int fbest = -1;
    for (int q = 0; q <= 2 * fine; ++q) {
        if (fc[q] == fc[q] && (fbest < 0 || fc[q] < fc[fbest])) fbest = q;
    }
    out.neighbours_used = used;
    if (fbest < 0) return out;
    float frac = 0;
    if (fbest > 0 && fbest < 2 * fine && fc[fbest - 1] == fc[fbest - 1] && fc[fbest + 1] == fc[fbest + 1]) {
        const float c0 = fc[fbest - 1], c1 = fc[fbest], c2 = fc[fbest + 1];
        const float den = c0 - 2 * c1 + c2;
        if (den > 1e-12f) {
            frac = 0.5f * (c0 - c2) / den;
            frac = frac < -0.5f ? -0.5f : (frac > 0.5f ? 0.5f : frac);
        }
    }
    const float w = c.w_min + dw * static_cast<float>(best) + fw * (static_cast<float>(fbest - fine) + frac);
    // Confidence from the coarse sweep alone (one cost function).
    float conf = median > 1e-9f ? (median - coarse_best) / median : 0.0f;
    conf = conf < 0 ? 0 : (conf > 1 ? 1 : conf);
    out.confidence = conf;
    if (conf < c.min_confidence || !(w > 0)) return out;
    if (c.edge && (w < c.w_min || w > c.w_max)) return out;  // refined outside the range
    out.v = 1.0f / w;
    return out;
}

}  // namespace nirtrack::depth::kernel
