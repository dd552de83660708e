// eti bench sim: ms/step of the particle engine at 1 and 2 threads for three scenes (a 64 x 64 cloth,
// a 6,000-particle soft block, a 4,500-particle dam break), each with its error figure, and a check that the final
// states are bit-identical across thread counts.
#include <fmt/format.h>

#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <iostream>
#include <numbers>
#include <unordered_map>
#include <vector>

#include "eti/bench/scaling_plot.hpp"
#include "eti/bench/timing_scenes.hpp"
#include "eti/common/error.hpp"
#include "eti/geometry/clusters.hpp"
#include "eti/sim/builder.hpp"
#include "eti/sim/step.hpp"
#include "registry.hpp"

namespace {
using namespace eti::sim;
namespace geo = eti::geometry;

// ---------------------------------------------------------------------------------------------------------------
// The plain reference: a small serial PBD written independently of the engine (it reads only the scene's declared
// data from the Model: particles, masses, constraint lists, cluster members, shapes). Gauss-Seidel in the order the
// constraints were declared, the XPBD update (Macklin et al. 2016; compliance 0 is PBD with k = 1), the same
// substeps and iterations; for the fluid a plain Jacobi PBF (Macklin & Mueller 2013) with the same kernels and
// parameters. Its error figures are the yardstick for "no worse than a plain reference PBD".
namespace reference {
struct Body {
  std::vector<Eigen::Vector3d> x, v, p;
  std::vector<double> w;
  explicit Body(const Model& model)
      : x(model.rest_positions_m),
        v(model.initial_velocities_m_per_s),
        p(model.rest_positions_m),
        w(model.inverse_masses_per_kg) {}
  void predict(const Model& model, double h) {
    for (std::size_t i = 0; i < x.size(); ++i) {
      if (w[i] > 0.0) v[i] += h * model.settings.gravity_m_per_s2;
      p[i] = w[i] > 0.0 ? Eigen::Vector3d(x[i] + h * v[i]) : x[i];
    }
  }
  void commit(double h) {
    for (std::size_t i = 0; i < x.size(); ++i) {
      v[i] = (p[i] - x[i]) / h;
      x[i] = p[i];
    }
  }
};

double xpbd_step(const Stiffness& s, double c, double weight, double& lambda, double h) {
  if (s.kind == Stiffness::Kind::pbd) return -s.value * c / weight;
  const double alpha = s.value / (h * h);
  const double dl = (-c - alpha * lambda) / (weight + alpha);
  lambda += dl;
  return dl;
}

/// Cloth: distances then bendings, each in declaration order. Returns the worst max relative stretch (%).
double cloth(const Model& model, int frames) {
  Body b(model);
  const double h = model.substep_dt_s();
  std::vector<double> ld(model.distances.size()), lb(model.bendings.size());
  double worst = 0.0;
  for (int f = 0; f < frames; ++f) {
    for (int s = 0; s < model.settings.substeps; ++s) {
      b.predict(model, h);
      std::fill(ld.begin(), ld.end(), 0.0);
      std::fill(lb.begin(), lb.end(), 0.0);
      for (int it = 0; it < model.settings.iterations; ++it) {
        for (std::size_t k = 0; k < model.distances.size(); ++k) {
          const DistanceConstraint& d = model.distances[k];
          Eigen::Vector3d& pa = b.p[static_cast<std::size_t>(d.a)];
          Eigen::Vector3d& pb = b.p[static_cast<std::size_t>(d.b)];
          const double wa = b.w[static_cast<std::size_t>(d.a)], wb = b.w[static_cast<std::size_t>(d.b)];
          const Eigen::Vector3d n = pa - pb;
          const double length = n.norm();
          if (wa + wb == 0.0 || length < 1e-12) continue;
          const double c = length - d.rest_length_m;
          const double dl = xpbd_step(c > 0 ? d.stretch : d.compress, c, wa + wb, ld[k], h);
          pa += wa * dl * n / length;
          pb -= wb * dl * n / length;
        }
        for (std::size_t k = 0; k < model.bendings.size(); ++k) {
          const BendingConstraint& bc = model.bendings[k];
          const std::size_t id[4] = {static_cast<std::size_t>(bc.wing_a), static_cast<std::size_t>(bc.wing_b),
                                     static_cast<std::size_t>(bc.edge_a), static_cast<std::size_t>(bc.edge_b)};
          const Eigen::Vector3d &x1 = b.p[id[0]], &x2 = b.p[id[1]], &x3 = b.p[id[2]], &x4 = b.p[id[3]];
          // Bridson et al. 2003: normals of (x1, x3, x4) and (x2, x4, x3), shared edge e = x4 - x3.
          const Eigen::Vector3d e = x4 - x3;
          const Eigen::Vector3d n1 = (x1 - x3).cross(x1 - x4), n2 = (x2 - x4).cross(x2 - x3);
          const double el = e.norm();
          if (el < 1e-12 || n1.squaredNorm() < 1e-24 || n2.squaredNorm() < 1e-24) continue;
          const double angle = std::atan2(n1.cross(n2).dot(e) / el, n1.dot(n2));
          const Eigen::Vector3d u1 = n1 / n1.squaredNorm(), u2 = n2 / n2.squaredNorm();
          const Eigen::Vector3d g[4] = {-el * u1, -el * u2, -((x1 - x4).dot(e) / el * u1 + (x2 - x4).dot(e) / el * u2),
                                        (x1 - x3).dot(e) / el * u1 + (x2 - x3).dot(e) / el * u2};
          double weight = 0.0;
          for (int q = 0; q < 4; ++q) weight += b.w[id[q]] * g[q].squaredNorm();
          if (weight < 1e-30) continue;
          double c = angle - bc.rest_angle_rad;
          if (c > std::numbers::pi) c -= 2.0 * std::numbers::pi;
          if (c <= -std::numbers::pi) c += 2.0 * std::numbers::pi;
          const double dl = xpbd_step(bc.stiffness, c, weight, lb[k], h);
          for (int q = 0; q < 4; ++q) b.p[id[q]] += b.w[id[q]] * dl * g[q];
        }
      }
      b.commit(h);
    }
    for (const DistanceConstraint& d : model.distances)
      worst = std::max(
          worst, ((b.x[static_cast<std::size_t>(d.a)] - b.x[static_cast<std::size_t>(d.b)]).norm() - d.rest_length_m) /
                     d.rest_length_m);
  }
  return 100.0 * worst;
}

/// Best rotation and centre of cluster c at positions q (Kabsch by SVD); writes the goals of its members.
void cluster_goals(const ClusterSet& set, std::size_t c, const std::vector<Eigen::Vector3d>& q,
                   std::vector<Eigen::Vector3d>& goals) {
  const auto begin = static_cast<std::size_t>(set.offsets[c]), end = static_cast<std::size_t>(set.offsets[c + 1]);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double total = 0.0;
  for (std::size_t k = begin; k < end; ++k) {
    centre += set.member_weights[k] * q[static_cast<std::size_t>(set.members[k])];
    total += set.member_weights[k];
  }
  centre /= total;
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  for (std::size_t k = begin; k < end; ++k)
    a += set.member_weights[k] * (q[static_cast<std::size_t>(set.members[k])] - centre) *
         set.member_rest_offsets_m[k].transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(a, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d flip = Eigen::Matrix3d::Identity();
  flip(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  const Eigen::Matrix3d r = svd.matrixU() * flip * svd.matrixV().transpose();
  goals.resize(end - begin);
  for (std::size_t k = begin; k < end; ++k) goals[k - begin] = r * set.member_rest_offsets_m[k] + centre;
}

/// Soft block: the blended goals of seed eq. 4.21 (Jacobi over clusters: every cluster fits the same positions, then
/// each particle moves by the mean over its clusters of alpha (goal - p)), then the floor (plane y = 0) with Coulomb
/// friction. Returns the worst max goal distance (mm). A reference that moves each particle fully toward each of its
/// clusters in turn (Gauss-Seidel, unblended) is about as many times stiffer as clusters hold a particle, a different
/// material, whose smaller goal distance (17.8 against the engine's 30.7 mm) is not the same problem's.
double soft_block(const Model& model, int frames) {
  Body b(model);
  const double h = model.substep_dt_s();
  const ClusterSet& set = model.clusters;
  const double radius = model.settings.particle_radius_m;
  const ShapeMaterial& floor = model.shapes.front().material;
  std::vector<Eigen::Vector3d> goals;
  std::vector<int> holding(b.p.size(), 0);  // clusters holding each particle
  for (const std::int32_t member : set.members) ++holding[static_cast<std::size_t>(member)];
  std::vector<Eigen::Vector3d> pull(b.p.size());
  double worst = 0.0;
  for (int f = 0; f < frames; ++f) {
    for (int s = 0; s < model.settings.substeps; ++s) {
      b.predict(model, h);
      for (int it = 0; it < model.settings.iterations; ++it) {
        std::fill(pull.begin(), pull.end(), Eigen::Vector3d::Zero());
        for (std::size_t c = 0; c < set.size(); ++c) {
          cluster_goals(set, c, b.p, goals);
          for (auto k = static_cast<std::size_t>(set.offsets[c]); k < static_cast<std::size_t>(set.offsets[c + 1]);
               ++k) {
            const auto i = static_cast<std::size_t>(set.members[k]);
            pull[i] += set.stiffness[c] * (goals[k - static_cast<std::size_t>(set.offsets[c])] - b.p[i]);
          }
        }
        for (std::size_t i = 0; i < b.p.size(); ++i)
          if (b.w[i] > 0.0 && holding[i] > 0) b.p[i] += pull[i] / holding[i];
        for (std::size_t i = 0; i < b.p.size(); ++i) {
          const double depth = radius - b.p[i].y();
          if (depth <= 0.0 || b.w[i] == 0.0) continue;
          b.p[i].y() = radius;
          Eigen::Vector3d slip = b.p[i] - b.x[i];
          slip.y() = 0.0;
          const double length = slip.norm();
          if (length < floor.static_friction * depth)
            b.p[i] -= slip;
          else if (length > 0.0)
            b.p[i] -= std::min(floor.dynamic_friction * depth / length, 1.0) * slip;
        }
      }
      b.commit(h);
    }
    for (std::size_t c = 0; c < set.size(); ++c) {
      cluster_goals(set, c, b.x, goals);
      for (auto k = static_cast<std::size_t>(set.offsets[c]); k < static_cast<std::size_t>(set.offsets[c + 1]); ++k)
        worst = std::max(
            worst, (goals[k - static_cast<std::size_t>(set.offsets[c])] - b.x[static_cast<std::size_t>(set.members[k])])
                       .norm());
    }
  }
  return 1000.0 * worst;
}

/// The plain PBF's kernels, constants and per-particle scratch, shared by the stages of a substep.
struct ReferenceFluid {
  const FluidSettings& fl;
  double h, kh, rho0, mass, volume, radius, poly6, spiky;
  double epsilon = 0.0, tensile = 0.0, w_dq = 0.0;
  std::vector<std::vector<std::int32_t>> near;
  std::vector<double> lambda, density;
  std::vector<Eigen::Vector3d> delta, v_new;

  ReferenceFluid(const Model& model, std::size_t n)
      : fl(*model.fluid),
        h(model.substep_dt_s()),
        kh(fl.kernel_radius_m),
        rho0(fl.rest_density_kg_per_m3),
        mass(model.masses_kg.front()),
        volume(mass / rho0),
        radius(model.settings.particle_radius_m),
        poly6(315.0 / (64.0 * std::numbers::pi * std::pow(kh, 9))),
        spiky(-45.0 / (std::numbers::pi * std::pow(kh, 6))),
        near(n),
        lambda(n),
        density(n),
        delta(n),
        v_new(n) {
    // G: sum_j |grad_j C|^2 inside a lattice at the rest spacing (what relaxation and tensile_k are relative to).
    const double spacing = std::cbrt(volume);
    double g_scale = 0.0;
    for (int k = -3; k <= 3; ++k)
      for (int j = -3; j <= 3; ++j)
        for (int i = -3; i <= 3; ++i)
          g_scale += (volume * grad_spiky(spacing * Eigen::Vector3d(i, j, k))).squaredNorm();
    // The tensile push per substep (FluidSettings::tensile_reference_substep_s): shared over the iterations, scaled
    // by (h / h_ref)^2 below the reference substep.
    const double h_ratio = std::min(1.0, h / fl.tensile_reference_substep_s);
    const int sweeps = model.settings.fluid_iteration_count();
    epsilon = fl.relaxation * g_scale;
    tensile = fl.tensile_k / g_scale * h_ratio * h_ratio / sweeps;
    w_dq = w_poly6(std::pow(fl.tensile_dq_ratio * kh, 2));
  }

  double w_poly6(double r2) const { return r2 < kh * kh ? poly6 * std::pow(kh * kh - r2, 3) : 0.0; }

  Eigen::Vector3d grad_spiky(const Eigen::Vector3d& d) const {
    const double r = d.norm();
    return (r < kh && r > 1e-9) ? Eigen::Vector3d(spiky * (kh - r) * (kh - r) / r * d) : Eigen::Vector3d::Zero();
  }

  // Every particle's neighbours within the kernel radius, by a hashed grid of kernel-sized cells.
  void find_neighbours(const std::vector<Eigen::Vector3d>& q) {
    const std::size_t n = q.size();
    std::unordered_map<std::int64_t, std::vector<std::int32_t>> grid;
    auto key = [&](int x, int y, int z) {
      return (std::int64_t(x) * 73856093) ^ (std::int64_t(y) * 19349663) ^ (std::int64_t(z) * 83492791);
    };
    auto cell = [&](const Eigen::Vector3d& at) {
      return Eigen::Vector3i(int(std::floor(at.x() / kh)), int(std::floor(at.y() / kh)), int(std::floor(at.z() / kh)));
    };
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3i c = cell(q[i]);
      grid[key(c.x(), c.y(), c.z())].push_back(static_cast<std::int32_t>(i));
    }
    for (std::size_t i = 0; i < n; ++i) {
      near[i].clear();
      const Eigen::Vector3i c = cell(q[i]);
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const auto found = grid.find(key(c.x() + dx, c.y() + dy, c.z() + dz));
            if (found == grid.end()) continue;
            for (const std::int32_t j : found->second)
              if (static_cast<std::size_t>(j) != i && (q[i] - q[static_cast<std::size_t>(j)]).squaredNorm() < kh * kh)
                near[i].push_back(j);
          }
    }
  }

  double density_of(const std::vector<Eigen::Vector3d>& q, std::size_t i) const {
    double sum = w_poly6(0.0);
    for (const std::int32_t j : near[i]) sum += w_poly6((q[i] - q[static_cast<std::size_t>(j)]).squaredNorm());
    return mass * sum;
  }

  // One Jacobi iteration of the unilateral density constraint with the tensile term, then the box walls as clamps.
  void project_density(Body& b) {
    const std::size_t n = b.p.size();
    for (std::size_t i = 0; i < n; ++i) {
      const double c = density_of(b.p, i) / rho0 - 1.0;
      lambda[i] = 0.0;
      if (c <= 0.0) continue;
      Eigen::Vector3d gi = Eigen::Vector3d::Zero();
      double sum = 0.0;
      for (const std::int32_t j : near[i]) {
        const Eigen::Vector3d g = volume * grad_spiky(b.p[i] - b.p[static_cast<std::size_t>(j)]);
        gi += g;
        sum += g.squaredNorm();
      }
      lambda[i] = -c / (sum + gi.squaredNorm() + epsilon);
    }
    for (std::size_t i = 0; i < n; ++i) {
      delta[i].setZero();
      for (const std::int32_t j : near[i]) {
        const Eigen::Vector3d d = b.p[i] - b.p[static_cast<std::size_t>(j)];
        const double s_corr = -tensile * std::pow(w_poly6(d.squaredNorm()) / w_dq, fl.tensile_n);
        delta[i] += (lambda[i] + lambda[static_cast<std::size_t>(j)] + s_corr) * grad_spiky(d);
      }
      delta[i] *= volume;
    }
    for (std::size_t i = 0; i < n; ++i) {
      b.p[i] += delta[i];
      b.p[i].y() = std::max(b.p[i].y(), radius);  // the box of the bench scene: floor, x in [0, 0.8], z in [0, 0.3]
      b.p[i].x() = std::clamp(b.p[i].x(), radius, 0.8 - radius);
      b.p[i].z() = std::clamp(b.p[i].z(), radius, 0.3 - radius);
    }
  }

  // XSPH viscosity on the committed velocities.
  void apply_xsph(Body& b) {
    const std::size_t n = b.x.size();
    for (std::size_t i = 0; i < n; ++i) density[i] = density_of(b.x, i);
    for (std::size_t i = 0; i < n; ++i) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (const std::int32_t j : near[i]) {
        const auto jj = static_cast<std::size_t>(j);
        sum += (mass / density[jj]) * w_poly6((b.x[i] - b.x[jj]).squaredNorm()) * (b.v[jj] - b.v[i]);
      }
      v_new[i] = b.v[i] + fl.xsph_viscosity * sum;
    }
    b.v = v_new;
  }
};

/// Dam break: plain Jacobi PBF with the unilateral density constraint, spiky gradients, the same relaxation and
/// tensile term, XSPH, and the box walls as clamps. Returns the worst max compression (%).
double dam_break(const Model& model, int frames) {
  Body b(model);
  ReferenceFluid fluid(model, b.x.size());
  double worst = 0.0;
  for (int f = 0; f < frames; ++f) {
    for (int s = 0; s < model.settings.substeps; ++s) {
      b.predict(model, fluid.h);
      fluid.find_neighbours(b.p);
      for (int it = 0; it < model.settings.iterations; ++it) fluid.project_density(b);
      b.commit(fluid.h);
      fluid.apply_xsph(b);
    }
    fluid.find_neighbours(b.x);
    for (std::size_t i = 0; i < b.x.size(); ++i) worst = std::max(worst, fluid.density_of(b.x, i) / fluid.rho0 - 1.0);
  }
  return 100.0 * worst;
}
}  // namespace reference

struct BenchOptions {
  int frames = 200;
  std::vector<int> threads{1, 2};
  std::vector<std::string> scenes;  // empty: all
  bool reference = true;            // also run the plain serial reference PBD
  bool size = false;                // the cloth and the dam break at 1, 2, 4 and 8 times the particles
  std::string plot = "bench-sim-scaling.svg";
};

/// `--size`: ms/step and ms per 1,000 particles of the cloth and the dam break at 1x to 8x their particles, and a
/// log-log plot of ms/step against particles.
void run_size_bench(const BenchOptions& options) {
  std::cout << fmt::format("{:<18} {:>6} {:>9} {:>7} {:>10} {:>14}\n", "scene", "factor", "particles", "threads",
                           "ms/step", "ms/1k particles");
  std::vector<eti::bench::ScalingSeries> series;
  for (const std::string key : {"cloth", "dam"}) {
    const std::string label = key == std::string("cloth") ? "cloth" : "dam break";
    for (const int threads : options.threads)
      series.push_back({fmt::format("{}, {} thread{}", label, threads, threads == 1 ? "" : "s"), {}});
    for (const double factor : {1.0, 2.0, 4.0, 8.0}) {
      const eti::bench::TimingScene scene = key == std::string("cloth") ? eti::bench::cloth_timing_scene(false, factor)
                                                                        : eti::bench::dam_break_timing_scene(factor);
      const auto particles = static_cast<double>(scene.model.particle_count());
      for (std::size_t t = 0; t < options.threads.size(); ++t) {
        const eti::bench::TimingRun run = eti::bench::time_scene(scene, options.threads[t], options.frames);
        series[series.size() - options.threads.size() + t].points.push_back({particles, run.ms_per_step});
        std::cout << fmt::format("{:<18} {:>5.0f}x {:>9.0f} {:>7} {:>10.3f} {:>14.4f}\n", scene.name, factor, particles,
                                 options.threads[t], run.ms_per_step, 1000.0 * run.ms_per_step / particles);
      }
    }
  }
  eti::bench::write_scaling_svg(
      series, fmt::format("eti bench sim --size --frames {}: ms per step against particles", options.frames),
      options.plot);
  std::cout << "plot: " << options.plot << "\n";
}

void run_bench(const BenchOptions& options) {
  if (options.frames < 1) throw eti::Error("bench sim: --frames must be >= 1");
  if (options.size) return run_size_bench(options);
  struct Maker {
    std::string key;
    eti::bench::TimingScene (*make)();
    double (*reference)(const Model&, int frames);
  };
  const std::vector<Maker> makers{
      {"cloth", [] { return eti::bench::cloth_timing_scene(false); }, reference::cloth},
      {"cloth-flipped", [] { return eti::bench::cloth_timing_scene(true); }, reference::cloth},
      {"block", eti::bench::soft_block_timing_scene, reference::soft_block},
      {"dam", [] { return eti::bench::dam_break_timing_scene(); }, reference::dam_break}};
  for (const std::string& wanted : options.scenes) {
    bool known = false;
    for (const Maker& maker : makers) known = known || maker.key == wanted;
    if (!known)
      throw eti::Error(fmt::format("bench sim: unknown scene '{}' (cloth, cloth-flipped, block, dam)", wanted));
  }
  std::cout << fmt::format("{:<18} {:>9} {:>7} {:>10} {:>12}  {}\n", "scene", "particles", "threads", "ms/step",
                           "error", "(error figure: worst over the run)");
  for (const Maker& maker : makers) {
    if (!options.scenes.empty() &&
        std::find(options.scenes.begin(), options.scenes.end(), maker.key) == options.scenes.end())
      continue;
    const eti::bench::TimingScene scene = maker.make();
    double engine_error = 0.0;
    std::vector<std::uint64_t> hashes;
    for (const int threads : options.threads) {
      const eti::bench::TimingRun m = eti::bench::time_scene(scene, threads, options.frames);
      hashes.push_back(m.final_hash);
      engine_error = m.worst_error;
      std::cout << fmt::format("{:<18} {:>9} {:>7} {:>10.3f} {:>12.4f}  {}\n", scene.name, scene.model.particle_count(),
                               threads, m.ms_per_step, m.worst_error, scene.error_name);
    }
    bool identical = true;
    for (const std::uint64_t h : hashes) identical = identical && h == hashes.front();
    std::cout << fmt::format("{:<18} final state hash {:016x} {}\n", scene.name, hashes.front(),
                             identical ? "(bit-identical at every thread count)" : "(DIFFERS between thread counts)");
    if (options.reference) {
      const auto started = std::chrono::steady_clock::now();
      const double reference_error = maker.reference(scene.model, options.frames);
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count() /
                        options.frames;
      // A stretch past 100 rest lengths (1e4 %) is a reference that blew up, not a figure to divide by.
      const bool diverged = !(reference_error < 1e4);
      std::cout << fmt::format("{:<18} {:>9} {:>7} {:>10.3f} {:>12}  {} of the plain serial reference PBD; {}\n",
                               scene.name, scene.model.particle_count(), "ref", ms,
                               diverged ? "diverged" : fmt::format("{:.4f}", reference_error), scene.error_name,
                               diverged ? fmt::format("it passed {:.3g} %: the engine holds", reference_error)
                                        : fmt::format("engine / reference = {:.3f}", engine_error / reference_error));
    }
    if (!identical) throw eti::cli::ExitStatus{1};
  }
}

const eti::cli::Registration registration("bench sim", [](CLI::App& root) {
  CLI::App& bench = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  auto options = std::make_shared<BenchOptions>();
  CLI::App* command =
      bench.add_subcommand("sim", "Particle engine ms/step (cloth, soft block, dam break) at 1 and 2 threads");
  command->add_option("--frames", options->frames, "frames per measurement")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));
  command->add_option("--threads", options->threads, "thread counts to measure")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  command->add_option("--scene", options->scenes, "scenes to run: cloth, cloth-flipped, block, dam (default all)");
  command->add_flag("!--no-reference", options->reference, "skip the plain serial reference PBD");
  command->add_flag("--size", options->size,
                    "scaling: the cloth and the dam break at 1, 2, 4 and 8 times the particles, with a log-log plot");
  command->add_option("--plot", options->plot, "where --size writes its plot (SVG)")->capture_default_str();
  command->callback([options] { run_bench(*options); });
});
}  // namespace
