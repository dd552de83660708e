#pragma once
// Problem 3, the cloth pinned at two corners.
#include <Eigen/Core>
#include <vector>

#include "eti/bench/problem.hpp"

namespace eti::bench {
/// Positions after `frames` frames of the 12 x 12 cloth with stretch compliance `compliance` (m/N).
std::vector<Eigen::Vector3d> run_cloth(const SolverPoint& point, double compliance, int frames, double damping_per_s,
                                       double* ms_per_frame);
double cloth_rms_difference(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b);
double cloth_size_m();
/// Mean sag (m below the pins) after 3 s with damping: the static stiffness of the cloth at this setting.
double cloth_sag_m(const SolverPoint& point, double compliance);
Problem cloth_problem(double compliance);
}  // namespace eti::bench
