// Minimum-cost assignment (Hungarian / Kuhn-Munkres, O(n^2 m)) for the gated
// global association of markers to blobs (as in SORT). Costs >= kInfeasible
// are gates: such pairs are never assigned.
#pragma once

#include <vector>

namespace nirtrack::track {

inline constexpr double kInfeasible = 1e12;

// cost: rows x cols, row-major. Returns, for each row, the column assigned
// to it or -1. Minimises the total cost of the feasible pairs, with as many
// feasible pairs as possible first.
std::vector<int> solve_assignment(const std::vector<double>& cost, int rows, int cols);

}  // namespace nirtrack::track
