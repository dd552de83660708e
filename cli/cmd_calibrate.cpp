// eti calibrate PAIRS.csv: least-squares rigid transform from device space to world space (seed 5.2, eq. 5.1).
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <cmath>
#include <iostream>

#include "eti/common/error.hpp"
#include "eti/interaction/calibration.hpp"
#include "json_summary.hpp"
#include "registry.hpp"

namespace {
struct CalibrateOptions {
  std::string path;
  bool json = false;
};

void run_calibrate(const CalibrateOptions& options) {
  const std::string& path = options.path;
  const auto pairs = eti::interaction::read_point_pairs_csv(path);
  const eti::interaction::RigidFit fit = [&] {
    try {
      return eti::interaction::fit_rigid_transform(pairs);
    } catch (const eti::Error& e) {
      throw eti::Error(fmt::format("{}: {}", path, e.what()));
    }
  }();
  // Round-off below the printed precision is shown as 0 (not -0.000000000000).
  const auto clean = [](double v) { return std::abs(v) < 5e-13 ? 0.0 : v; };
  const Eigen::Matrix3d r = fit.rotation.unaryExpr(clean);
  const Eigen::Vector4d q = fit.pose().orientation.coeffs().unaryExpr(clean);  // x y z w
  if (options.json)
    return eti::cli::print_json(
        {{"pairs_path", path},
         {"pairs", fit.pair_count},
         {"rotation", {{r(0, 0), r(0, 1), r(0, 2)}, {r(1, 0), r(1, 1), r(1, 2)}, {r(2, 0), r(2, 1), r(2, 2)}}},
         {"translation_m", {fit.translation_m.x(), fit.translation_m.y(), fit.translation_m.z()}},
         {"quaternion_wxyz", {q[3], q[0], q[1], q[2]}},
         {"rms_residual_m", fit.rms_residual_m},
         {"max_residual_m", fit.max_residual_m}});
  std::cout << fmt::format("pairs: {}\n", fit.pair_count);
  std::cout << "rotation:\n";
  for (int i = 0; i < 3; ++i) std::cout << fmt::format("  {: .12f} {: .12f} {: .12f}\n", r(i, 0), r(i, 1), r(i, 2));
  std::cout << fmt::format("translation_m: {:.12g} {:.12g} {:.12g}\n", fit.translation_m.x(), fit.translation_m.y(),
                           fit.translation_m.z());
  std::cout << fmt::format("quaternion_wxyz: {:.12f} {:.12f} {:.12f} {:.12f}\n", q[3], q[0], q[1], q[2]);
  std::cout << fmt::format("rms_residual_m: {:.6g}\n", fit.rms_residual_m);
  std::cout << fmt::format("max_residual_m: {:.6g}\n", fit.max_residual_m);
}

const eti::cli::Registration registration("calibrate", [](CLI::App& root) {
  auto options = std::make_shared<CalibrateOptions>();
  CLI::App* command = root.add_subcommand(
      "calibrate", "Rigid transform device -> world from point pairs (CSV: dx,dy,dz,wx,wy,wz per line, metres)");
  command->add_option("pairs", options->path, "CSV of corresponding points")->required();
  eti::cli::add_json_flag(*command, options->json);
  command->callback([options] { run_calibrate(*options); });
});
}  // namespace
