// The qp's ``preview`` sign policy: the dynamic programme over predicted tasks, compiled.
//
// Compiled twin of solvers.resolvers.qp.preview.plan_null_path (same arguments, same answers,
// tests/solvers/resolvers/qp/test_preview.py); the maths is in that module's docstring. Why
// compiled: a plan evaluates the stage cost of every grid point of z (a few hundred) for every
// predicted task (up to 100) over seven joints; numpy does it in ~1 ms of call overhead per plan,
// a loop here in tens of microseconds. The constants below are the Python module's (a test
// compares the two functions, so a change on one side only fails it).

#include "arrays.hpp"

#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

namespace {

using native::ConstMatrixMap;
using native::InArray;
using native::kInf;
namespace py = pybind11;

constexpr double kMarginWeight = 1e-4;   // preview.MARGIN_WEIGHT
constexpr double kSpeedWeight = 1e-4;    // preview.SPEED_WEIGHT
constexpr double kBeyondLimits = 1e6;    // preview.BEYOND_LIMITS
constexpr int kCellsPerReach = 8;        // preview.GRID_CELLS_PER_REACH
constexpr double kMaxGridCells = 1024;   // preview.MAX_GRID_CELLS
constexpr double kTie = 1e-9;            // preview._TIE

// c_j(z) of preview.stage_costs for one task row at each z of `z`, into `out`.
void stage_costs(const std::vector<double>& z, const ConstMatrixMap& normals, const ConstMatrixMap& particulars,
                 const ConstMatrixMap& lowers, const ConstMatrixMap& uppers, Eigen::Index row, double stribeck_velocity,
                 double floor, std::vector<double>& out) {
    const Eigen::Index n = normals.cols();
    std::vector<double> scale(static_cast<size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) {
        const double bound = std::max(std::abs(lowers(row, i)), std::abs(uppers(row, i)));
        scale[static_cast<size_t>(i)] = (std::isfinite(bound) && bound > 0.0) ? 1.0 / bound : 0.0;
    }
    out.resize(z.size());
    for (size_t g = 0; g < z.size(); ++g) {
        double count = 0.0, margin = 0.0, speed = 0.0;
        bool beyond = false;
        for (Eigen::Index i = 0; i < n; ++i) {
            const double v = particulars(row, i) + z[g] * normals(row, i);
            const double magnitude = std::abs(v);
            if (magnitude < stribeck_velocity) count += 1.0;
            margin += std::max(1.0 - magnitude / floor, 0.0);
            const double scaled = v * scale[static_cast<size_t>(i)];
            speed += scaled * scaled;
            if (v < lowers(row, i) - 1e-12 || v > uppers(row, i) + 1e-12) beyond = true;
        }
        double cost = count;
        cost += kMarginWeight * margin;
        cost += kSpeedWeight * speed;
        out[g] = cost + kBeyondLimits * (beyond ? 1.0 : 0.0);
    }
}

// min of values[i - width .. i + width] (clipped to the grid) at each i.
std::vector<double> sliding_minimum(const std::vector<double>& values, long width) {
    if (width <= 0) return values;
    const long size = static_cast<long>(values.size());
    std::vector<double> out(values.size());
    for (long i = 0; i < size; ++i) {
        const long a = std::max(i - width, 0L), b = std::min(i + width, size - 1);
        out[static_cast<size_t>(i)] = *std::min_element(values.begin() + a, values.begin() + b + 1);
    }
    return out;
}

py::tuple plan_null_path(std::pair<double, double> window, double target, const InArray& normals_in,
                         const InArray& particulars_in, const InArray& lowers_in, const InArray& uppers_in,
                         double stribeck_velocity, double floor, const InArray& reaches_in) {
    const auto normals = native::matrix_arg(normals_in, "normals");
    const auto rows = normals.rows(), n = normals.cols();
    const auto particulars = native::matrix_arg(particulars_in, "particulars");
    const auto lowers = native::matrix_arg(lowers_in, "lowers");
    const auto uppers = native::matrix_arg(uppers_in, "uppers");
    for (const auto* m : {&particulars, &lowers, &uppers}) {
        if (m->rows() != rows || m->cols() != n) throw py::value_error("particulars, lowers, uppers must have the shape of normals");
    }
    const auto reaches = native::vector_arg(reaches_in, "reaches", rows - 1);
    const long steps = static_cast<long>(reaches.size());
    const double lo = window.first, hi = window.second;
    // candidates: np.unique(np.clip(np.append(np.linspace(lo, hi, 2 cells + 1), target), lo, hi))
    const int count = 2 * kCellsPerReach + 1;
    std::vector<double> candidates;
    const double step = (hi - lo) / (count - 1);
    for (int i = 0; i < count; ++i) candidates.push_back(i == count - 1 ? hi : i * step + lo);
    candidates.push_back(target);
    for (double& c : candidates) c = std::min(std::max(c, lo), hi);
    std::sort(candidates.begin(), candidates.end());
    candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
    std::vector<double> totals;
    stage_costs(candidates, normals, particulars, lowers, uppers, 0, stribeck_velocity, floor, totals);
    std::vector<double> next_z(candidates);
    if (steps > 0) {
        double total_reach = 0.0;
        for (long j = 0; j < steps; ++j) total_reach += reaches(j);
        const double spacing = std::max({reaches.minCoeff() / kCellsPerReach, (hi - lo + 2.0 * total_reach) / kMaxGridCells,
                                         1e-15});
        const long cells = static_cast<long>(std::ceil((hi - lo + 2.0 * total_reach) / spacing)) + 1;
        std::vector<double> grid(static_cast<size_t>(cells));
        for (long k = 0; k < cells; ++k) grid[static_cast<size_t>(k)] = lo - total_reach + spacing * static_cast<double>(k);
        std::vector<double> value, stage;
        stage_costs(grid, normals, particulars, lowers, uppers, steps, stribeck_velocity, floor, value);
        for (long j = steps - 1; j >= 1; --j) {  // V_j = c_j + the best V_{j+1} within reach
            std::vector<double> best = sliding_minimum(value, static_cast<long>(reaches(j) / spacing));
            stage_costs(grid, normals, particulars, lowers, uppers, j, stribeck_velocity, floor, stage);
            for (size_t k = 0; k < best.size(); ++k) best[k] += stage[k];
            value.swap(best);
        }
        const long width = static_cast<long>(reaches(0) / spacing);
        for (size_t c = 0; c < candidates.size(); ++c) {
            const long middle = static_cast<long>(std::nearbyint((candidates[c] - grid[0]) / spacing));
            const long a = std::max(middle - width, 0L), b = std::min(middle + width, cells - 1);
            double least = kInf;
            for (long k = a; k <= b; ++k) least = std::min(least, value[static_cast<size_t>(k)]);
            long choice = -1;
            for (long k = a; k <= b; ++k) {  // the least motion among equals (first at equal distance)
                if (value[static_cast<size_t>(k)] <= least + kTie &&
                    (choice < 0 || std::labs(k - middle) < std::labs(choice - middle))) {
                    choice = k;
                }
            }
            next_z[c] = grid[static_cast<size_t>(choice)];
            totals[c] += least;
        }
    }
    double least = kInf;
    for (double t : totals) least = std::min(least, t);
    size_t pick = 0;
    bool found = false;
    for (size_t c = 0; c < candidates.size(); ++c) {
        if (totals[c] <= least + kTie &&
            (!found || std::abs(candidates[c] - target) < std::abs(candidates[pick] - target))) {
            pick = c;
            found = true;
        }
    }
    const double z = candidates[pick];
    auto now = native::new_vector(n), following = native::new_vector(n);
    auto now_view = native::vector_view(now), next_view = native::vector_view(following);
    for (Eigen::Index i = 0; i < n; ++i) {
        now_view(i) = particulars(0, i) + z * normals(0, i);
        next_view(i) = steps == 0 ? now_view(i) : particulars(1, i) + next_z[pick] * normals(1, i);
    }
    return py::make_tuple(z, now, following, least);
}

}  // namespace

void register_preview(pybind11::module_& m) {
    m.def("plan_null_path", &plan_null_path, py::arg("window"), py::arg("target"), py::arg("normals"),
          py::arg("particulars"), py::arg("lowers"), py::arg("uppers"), py::arg("stribeck_velocity"), py::arg("floor"),
          py::arg("reaches"),
          "Compiled twin of solvers.resolvers.qp.preview.plan_null_path: (z, now, next, cost).");
}
