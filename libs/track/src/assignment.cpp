#include "nirtrack/track/assignment.h"

#include <algorithm>
#include <limits>

namespace nirtrack::track {

namespace {
// Rectangular Hungarian with rows <= cols (potentials, e-maxx formulation).
std::vector<int> hungarian(const std::vector<double>& a, int n, int m) {
    const double inf = std::numeric_limits<double>::infinity();
    std::vector<double> u(n + 1, 0), v(m + 1, 0), minv(m + 1);
    std::vector<int> p(m + 1, 0), way(m + 1, 0);
    std::vector<char> used(m + 1);
    for (int i = 1; i <= n; ++i) {
        p[0] = i;
        int j0 = 0;
        std::fill(minv.begin(), minv.end(), inf);
        std::fill(used.begin(), used.end(), 0);
        do {
            used[j0] = 1;
            const int i0 = p[j0];
            double delta = inf;
            int j1 = 0;
            for (int j = 1; j <= m; ++j) {
                if (used[j]) continue;
                const double cur = a[static_cast<size_t>(i0 - 1) * m + (j - 1)] - u[i0] - v[j];
                if (cur < minv[j]) {
                    minv[j] = cur;
                    way[j] = j0;
                }
                if (minv[j] < delta) {
                    delta = minv[j];
                    j1 = j;
                }
            }
            for (int j = 0; j <= m; ++j) {
                if (used[j]) {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
        } while (p[j0] != 0);
        do {
            const int j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
        } while (j0);
    }
    std::vector<int> row_to_col(n, -1);
    for (int j = 1; j <= m; ++j) {
        if (p[j] > 0) row_to_col[p[j] - 1] = j - 1;
    }
    return row_to_col;
}
}  // namespace

std::vector<int> solve_assignment(const std::vector<double>& cost, int rows, int cols) {
    std::vector<int> result(rows, -1);
    if (rows == 0 || cols == 0) return result;
    // Pad with "unassigned" columns so every row can stay unmatched at a cost
    // just below the gate; feasible pairs always win over staying unmatched.
    const int m = cols + rows;
    std::vector<double> a(static_cast<size_t>(rows) * m);
    for (int i = 0; i < rows; ++i) {
        for (int j = 0; j < cols; ++j)
            a[static_cast<size_t>(i) * m + j] =
                std::min(cost[static_cast<size_t>(i) * cols + j], kInfeasible);
        for (int j = cols; j < m; ++j)
            a[static_cast<size_t>(i) * m + j] = (j - cols == i) ? kInfeasible * 0.5 : kInfeasible * 2;
    }
    const std::vector<int> r = hungarian(a, rows, m);
    for (int i = 0; i < rows; ++i) {
        if (r[i] >= 0 && r[i] < cols && cost[static_cast<size_t>(i) * cols + r[i]] < kInfeasible)
            result[i] = r[i];
    }
    return result;
}

}  // namespace nirtrack::track
