// eti scene list | show NAME | check FILE | time NAME | export-meshes NAME DIR: the built-in scenes, what a scene
// builds, checking a scene file, timing it, and writing its labelled part meshes (the frame patient meshes register
// to).
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "eti/airway/scene.hpp"
#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"
#include "eti/geometry/mesh_io.hpp"
#include "eti/schema/scene.hpp"
#include "registry.hpp"
#include "scene_timing.hpp"

namespace {
void print_summary(const eti::airway::AirwayScene& scene) {
  const auto& d = scene.description;
  const auto& b = scene.bodies;
  const auto& p = scene.anatomy.parameters;
  std::cout << fmt::format("scene '{}' (version {}): {}\n", d.name, d.version, d.description);
  std::cout << fmt::format("patient: {} ({} kg), lips to glottis {:.1f} cm, trachea lumen {:.1f} mm, tongue x{:.2f}\n",
                           d.patient_preset, d.patient_mass_kg, 100.0 * p.lips_to_glottis_m,
                           2000.0 * p.trachea_inner_radius_m, p.tongue_scale);
  std::cout << fmt::format("solver: dt {:.4f} s, {} substeps x {} iterations, particle spacing {:.2f} mm\n",
                           scene.model.settings.frame_dt_s, scene.model.settings.substeps,
                           scene.model.settings.iterations, 1000.0 * p.particle_spacing_m);
  std::cout << fmt::format(
      "particles {}: skull {}, mandible {}, neck {}, tissue {} ({} pinned), epiglottis {}, "
      "tongue {}, ETT {}, saliva pool {}\n",
      scene.model.particle_count(), b.skull.count, b.mandible.count, b.neck.count, b.tissue.count,
      b.pinned_tissue.size(), b.epiglottis.count, b.tongue.count, b.ett.count, b.saliva.count);
  const auto& holding_frames = scene.model.clusters.holding_frames;
  std::cout << fmt::format(
      "clusters {} (tissue {}, tongue {}, epiglottis 1; {} held by one bone), distances {}, springs {}, shapes {}\n",
      scene.model.clusters.size(), b.tissue_clusters.count, b.tongue_clusters.count,
      std::count_if(holding_frames.begin(), holding_frames.end(), [](std::int32_t f) { return f >= 0; }),
      scene.model.distances.size(), scene.model.particle_attachments.size(), scene.model.shapes.size());
  std::cout << fmt::format("instruments: laryngoscope {}, ETT {}, suction {}\n",
                           scene.laryngoscope ? scene.laryngoscope->blade_name : "none",
                           scene.ett ? fmt::format("{:.1f} mm", 1000.0 * scene.ett->inner_diameter_m) : "none",
                           scene.suction ? "yes" : "none");
  const double deg = 180.0 / 3.14159265358979323846;
  std::cout << fmt::format(
      "controls (deg): head elevation [{:.0f}, {:.0f}], jaw opening [{:.0f}, {:.1f}], table "
      "[{:.0f}, {:.0f}]\n",
      scene.limits.head_elevation.min_rad * deg, scene.limits.head_elevation.max_rad * deg,
      scene.limits.jaw_opening.min_rad * deg, scene.limits.jaw_opening.max_rad * deg,
      scene.limits.table_angle.min_rad * deg, scene.limits.table_angle.max_rad * deg);
  std::size_t triangles = 0;
  for (const auto& mesh : scene.meshes) triangles += mesh.rest_mesh.triangles.size();
  std::cout << fmt::format("render meshes: {} labelled parts, {} triangles\n", scene.meshes.size(), triangles);
  for (const eti::schema::PatientMesh& mesh : d.patient_meshes)
    std::cout << fmt::format("patient mesh: {} from {} ({} bytes of {}, units {} m)\n", mesh.part,
                             mesh.file_name.empty() ? "(no file name)" : mesh.file_name, mesh.bytes.size(), mesh.format,
                             mesh.metres_per_unit);
}

struct ExportOptions {
  std::string scene;
  std::string directory;
  std::string format = "stl";
};

// Writes every part's rest mesh in mm (what 3D Slicer and ITK-SNAP use), one file per part, and prints the scene-file
// entries that would read them back: a patient segmentation is registered to these before it replaces one.
void export_meshes(const ExportOptions& options) {
  const auto description = eti::schema::parse_scene(eti::schema::load_scene_text(options.scene), options.scene);
  const eti::airway::AirwayScene scene = eti::airway::build_airway_scene(description);
  const auto format = eti::geometry::mesh_format_from_name(options.format);
  if (!format) throw eti::Error(fmt::format("unknown mesh format '{}' (stl, ply, obj)", options.format));
  const std::filesystem::path directory(options.directory);
  std::filesystem::create_directories(directory);
  nlohmann::json entries = nlohmann::json::array();
  for (const eti::airway::AnatomyPart& part : scene.anatomy.parts) {
    eti::geometry::MeshData mesh_mm = part.mesh;
    for (Eigen::Vector3d& v : mesh_mm.vertices) v *= 1e3;
    const std::string label(eti::airway::part_label(part.part));
    const std::filesystem::path file = directory / (label + "." + options.format);
    eti::write_text_atomically(file, eti::geometry::write_mesh(mesh_mm, *format));
    std::cout << fmt::format("{:<12} {:>7} triangles  {}\n", label, mesh_mm.triangles.size(), file.string());
    if (eti::airway::part_is_replaceable(part.part))
      entries.push_back({{"part", label}, {"file", file.string()}, {"units", "mm"}});
  }
  // The airway lumen (what the body tissue grows around), at half the parts' cell: a patient lumen registered to it
  // replaces the tissue's shape.
  eti::geometry::MeshData lumen_mm =
      eti::airway::airway_lumen_mesh(scene.anatomy, 0.00075 * scene.anatomy.parameters.layout_scale);
  lumen_mm.triangle_labels.clear();
  for (Eigen::Vector3d& v : lumen_mm.vertices) v *= 1e3;
  const std::string lumen_label(eti::airway::kAirwayLumenLabel);
  const std::filesystem::path lumen_file = directory / (lumen_label + "." + options.format);
  eti::write_text_atomically(lumen_file, eti::geometry::write_mesh(lumen_mm, *format));
  std::cout << fmt::format("{:<12} {:>7} triangles  {}\n", lumen_label, lumen_mm.triangles.size(), lumen_file.string());
  entries.push_back({{"part", lumen_label}, {"file", lumen_file.string()}, {"units", "mm"}});
  std::cout << "patient.meshes entries (scene version 1.2) that read the replaceable parts and the airway lumen back:\n"
            << entries.dump(2) << "\n";
}

// Options of `eti scene time`: any scene (built-in or file, so also term-coarse and solver variants), unlike
// `eti bench scene` which times the two built-in scenes with saliva forced on.
struct TimeOptions {
  std::string scene;
  int frames = 60;
  std::vector<int> threads{1, 2};
  int substeps = 0;    // 0: the scene's
  int iterations = 0;  // 0: the scene's
};

void time_scene(const TimeOptions& options) {
  auto description = eti::schema::parse_scene(eti::schema::load_scene_text(options.scene), options.scene);
  if (options.substeps > 0) description.solver.substeps = options.substeps;
  if (options.iterations > 0) description.solver.iterations = options.iterations;
  const eti::airway::AirwayScene scene = eti::airway::build_airway_scene(description);
  std::cout << fmt::format(
      "{}: {} particles (tissue {}, {} pinned; tongue {}; saliva pool {}), spacing {:.2f} mm, "
      "{} substeps x {} iterations, {} frames\n",
      description.name, scene.model.particle_count(), scene.bodies.tissue.count, scene.bodies.pinned_tissue.size(),
      scene.bodies.tongue.count, scene.bodies.saliva.count, 1e3 * scene.anatomy.parameters.particle_spacing_m,
      scene.model.settings.substeps, scene.model.settings.iterations, options.frames);
  std::cout << fmt::format("{:>7} {:>10} {:>10} {:>12} {:>11} {:>8} {:>16}\n", "threads", "ms/frame", "collide",
                           "constraints", "velocities", "status", "state hash");
  for (const int threads : options.threads) {
    const eti::cli::SceneTiming t = eti::cli::time_scene_frames(scene, options.frames, threads);
    std::cout << fmt::format("{:>7} {:>10.2f} {:>10.2f} {:>12.2f} {:>11.2f} {:>8} {:>16x}\n", threads, t.total_ms,
                             t.collide_ms, t.constraints_ms, t.velocities_ms, t.status, t.state_hash);
  }
}

const eti::cli::Registration registration("scene", [](CLI::App& root) {
  CLI::App& group = eti::cli::subcommand_group(root, "scene", "The built-in ETI scenes; check a scene file");
  CLI::App* list = group.add_subcommand("list", "List the built-in scenes");
  list->callback([] {
    for (const std::string& name : eti::schema::builtin_scene_names()) {
      const auto scene = eti::schema::parse_scene(eti::schema::builtin_scene_text(name), name);
      std::cout << fmt::format("{:<20} {}\n", name, scene.description);
    }
  });
  auto show_name = std::make_shared<std::string>();
  CLI::App* show = group.add_subcommand("show", "Build a scene (built-in name or .json file) and print what it holds");
  show->add_option("name", *show_name, "built-in scene name or path")->required();
  show->callback([show_name] {
    const auto description = eti::schema::parse_scene(eti::schema::load_scene_text(*show_name), *show_name);
    print_summary(eti::airway::build_airway_scene(description));
  });
  auto time_options = std::make_shared<TimeOptions>();
  CLI::App* time = group.add_subcommand("time", "Step a scene (name or file) and print ms per frame per phase");
  time->add_option("name", time_options->scene, "built-in scene name or path")->required();
  time->add_option("--frames", time_options->frames, "frames per run")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  time->add_option("--threads", time_options->threads, "thread counts to run")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  time->add_option("--substeps", time_options->substeps, "override the scene's substeps (default: the scene's own)")
      ->check(CLI::PositiveNumber);
  time->add_option("--iterations", time_options->iterations,
                   "override the scene's iterations (default: the scene's own)")
      ->check(CLI::PositiveNumber);
  time->callback([time_options] { time_scene(*time_options); });
  auto export_options = std::make_shared<ExportOptions>();
  CLI::App* exporter = group.add_subcommand(
      "export-meshes", "Write a scene's labelled part meshes (mm, anatomy frame) to a directory, one file per part");
  exporter->add_option("name", export_options->scene, "built-in scene name or path")->required();
  exporter->add_option("directory", export_options->directory, "output directory (created if missing)")->required();
  exporter->add_option("--format", export_options->format, "stl (binary), ply (ascii) or obj")
      ->check(CLI::IsMember({"stl", "ply", "obj"}));
  exporter->callback([export_options] { export_meshes(*export_options); });
  auto check_file = std::make_shared<std::string>();
  CLI::App* check = group.add_subcommand("check", "Check a scene file: strict reading, then building it");
  check->add_option("file", *check_file, "scene file (.json) or built-in name")->required();
  check->callback([check_file] {
    try {
      const auto description = eti::schema::parse_scene(eti::schema::load_scene_text(*check_file), *check_file);
      const auto scene = eti::airway::build_airway_scene(description);
      std::cout << fmt::format("{}: ok (scene '{}', {} particles)\n", *check_file, description.name,
                               scene.model.particle_count());
    } catch (const eti::Error& e) {
      std::string message = e.what();
      if (message.rfind(*check_file + ": ", 0) == 0) message.erase(0, check_file->size() + 2);
      std::cerr << fmt::format("{}: error: {}\n", *check_file, message);
      throw eti::cli::ExitStatus{1};
    }
  });
});
}  // namespace
