#include "eti/schema/scene.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "eti/common/atomic_file.hpp"
#include "eti/common/base64.hpp"
#include "eti/common/error.hpp"
#include "eti/schema/trial_log.hpp"

namespace eti::schema {
namespace {
using nlohmann::json;

// Reads one JSON object strictly: every key must be consumed, so a misspelt key is an error, not a default.
class ObjectReader {
 public:
  ObjectReader(const json& object, std::string path, std::string_view origin)
      : object_(object), path_(std::move(path)), origin_(origin) {
    if (!object_.is_object()) fail(path_, "should be an object");
  }

  [[noreturn]] void fail(const std::string& key, const std::string& problem) const {
    throw Error(fmt::format("{}: scene key '{}' {}", origin_, key, problem));
  }

  std::string key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  bool has(const std::string& key) const { return object_.contains(key); }

  const json& value(const std::string& key, bool required) {
    seen_.insert(key);
    if (!object_.contains(key)) {
      if (required) fail(key_path(key), "is missing");
      static const json null_value;
      return null_value;
    }
    return object_.at(key);
  }

  double number(const std::string& key, double fallback, double low, double high) {
    const json& v = value(key, false);
    if (v.is_null()) return fallback;
    if (!v.is_number()) fail(key_path(key), "should be a number");
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < low || x > high)
      fail(key_path(key), fmt::format("is {}, outside [{}, {}]", x, low, high));
    return x;
  }

  long long integer(const std::string& key, long long fallback, long long low, long long high) {
    const json& v = value(key, false);
    if (v.is_null()) return fallback;
    if (!v.is_number_integer()) fail(key_path(key), "should be an integer");
    const long long x = v.get<long long>();
    if (x < low || x > high) fail(key_path(key), fmt::format("is {}, outside [{}, {}]", x, low, high));
    return x;
  }

  bool boolean(const std::string& key, bool fallback) {
    const json& v = value(key, false);
    if (v.is_null()) return fallback;
    if (!v.is_boolean()) fail(key_path(key), "should be true or false");
    return v.get<bool>();
  }

  std::string text(const std::string& key, bool required, const std::vector<std::string>& allowed = {}) {
    const json& v = value(key, required);
    if (v.is_null()) return "";
    if (!v.is_string()) fail(key_path(key), "should be a string");
    std::string s = v.get<std::string>();
    if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), s) == allowed.end())
      fail(key_path(key), fmt::format("is '{}', not one of {}", s, json(allowed).dump()));
    return s;
  }

  ObjectReader child(const std::string& key) { return ObjectReader(value(key, true), key_path(key), origin_); }

  void finish() const {
    for (const auto& [key, unused] : object_.items())
      if (!seen_.contains(key)) fail(key_path(key), "is not a known key");
  }

 private:
  const json& object_;
  std::string path_;
  std::string origin_;
  std::set<std::string> seen_;
};

ControlRange read_control(ObjectReader& parent, const std::string& key, double low, double high) {
  ObjectReader reader = parent.child(key);
  ControlRange range;
  range.min_deg = reader.number("min", 0.0, low, high);
  range.max_deg = reader.number("max", 0.0, low, high);
  range.initial_deg = reader.number("initial", range.min_deg, low, high);
  reader.finish();
  if (range.min_deg > range.max_deg) parent.fail(parent.key_path(key), "has min > max");
  if (range.initial_deg < range.min_deg || range.initial_deg > range.max_deg)
    parent.fail(parent.key_path(key), "has initial outside [min, max]");
  return range;
}
std::array<double, 16> read_registration(ObjectReader& reader, const std::string& key) {
  std::array<double, 16> m = PatientMesh{}.registration;
  if (!reader.has(key)) return m;
  const json& rows = reader.value(key, true);
  const std::string path = reader.key_path(key);
  if (!rows.is_array() || rows.size() != 4) reader.fail(path, "should be a 4x4 matrix (four rows of four numbers)");
  for (std::size_t r = 0; r < 4; ++r) {
    if (!rows[r].is_array() || rows[r].size() != 4)
      reader.fail(path, "should be a 4x4 matrix (four rows of four numbers)");
    for (std::size_t c = 0; c < 4; ++c) {
      if (!rows[r][c].is_number() || !std::isfinite(rows[r][c].get<double>()))
        reader.fail(path, "should hold finite numbers");
      m[4 * r + c] = rows[r][c].get<double>();
    }
  }
  if (m[12] != 0.0 || m[13] != 0.0 || m[14] != 0.0 || m[15] != 1.0)
    reader.fail(path, "should have the last row [0, 0, 0, 1]");
  // Rigid: the rotation block's columns orthonormal and a right-handed frame (a mirror would turn the mesh inside out;
  // a scale belongs in `units`).
  double worst = 0.0;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      double dot = 0.0;
      for (int k = 0; k < 3; ++k) dot += m[4 * k + a] * m[4 * k + b];
      worst = std::max(worst, std::abs(dot - (a == b ? 1.0 : 0.0)));
    }
  const double det =
      m[0] * (m[5] * m[10] - m[6] * m[9]) - m[1] * (m[4] * m[10] - m[6] * m[8]) + m[2] * (m[4] * m[9] - m[5] * m[8]);
  if (worst > 1e-6)
    reader.fail(path, fmt::format("is not a rigid transform (rotation off orthonormal by {:.3g}; "
                                  "give a scale as units)",
                                  worst));
  if (det < 0.0) reader.fail(path, "is a mirror (determinant -1); a registration must be a rotation and translation");
  return m;
}

// A point in mm of the anatomy frame, read into metres; within 500 mm of the origin (the neck joint).
PatientLandmarks::Point read_point_mm(ObjectReader& reader, const json& value, const std::string& key) {
  if (!value.is_array() || value.size() != 3) reader.fail(key, "should be a point [x, y, z] in mm");
  PatientLandmarks::Point point{};
  for (std::size_t k = 0; k < 3; ++k) {
    if (!value[k].is_number() || !std::isfinite(value[k].get<double>()) || std::abs(value[k].get<double>()) > 500.0)
      reader.fail(key, "should hold three finite numbers within 500 mm of the neck joint");
    point[k] = 1e-3 * value[k].get<double>();
  }
  return point;
}

PatientLandmarks read_patient_landmarks(ObjectReader& reader) {
  PatientLandmarks out;
  const auto point = [&](const std::string& key) -> std::optional<PatientLandmarks::Point> {
    if (!reader.has(key)) return std::nullopt;
    return read_point_mm(reader, reader.value(key, true), reader.key_path(key));
  };
  if (reader.has("glottis_points")) {
    const std::string key = reader.key_path("glottis_points");
    const json& list = reader.value("glottis_points", true);
    if (!list.is_array() || list.size() != 3)
      reader.fail(key, "should be three points: anterior commissure, left and right vocal processes");
    std::array<PatientLandmarks::Point, 3> points{};
    for (std::size_t i = 0; i < 3; ++i) points[i] = read_point_mm(reader, list[i], key);
    // They must span a plane (the glottic opening is measured in it): twice the triangle's area, in m^2.
    double cross[3];
    const auto d = [&](int a, int k) {
      return points[static_cast<std::size_t>(a)][static_cast<std::size_t>(k)] - points[0][static_cast<std::size_t>(k)];
    };
    cross[0] = d(1, 1) * d(2, 2) - d(1, 2) * d(2, 1);
    cross[1] = d(1, 2) * d(2, 0) - d(1, 0) * d(2, 2);
    cross[2] = d(1, 0) * d(2, 1) - d(1, 1) * d(2, 0);
    if (std::sqrt(cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]) < 1e-7)
      reader.fail(key, "are (nearly) collinear: they must span the glottis plane (a triangle of at least 0.05 mm^2)");
    out.glottis_points_m = points;
  }
  out.epiglottis_tip_m = point("epiglottis_tip");
  out.uvula_tip_m = point("uvula_tip");
  out.mouth_entry_m = point("mouth_entry");
  out.upper_gum_m = point("upper_gum");
  const auto box = [&](const std::string& key) -> std::optional<PatientLandmarks::TubeBox> {
    if (!reader.has(key)) return std::nullopt;
    ObjectReader tube = reader.child(key);
    PatientLandmarks::TubeBox b;
    b.from_m = read_point_mm(tube, tube.value("from", true), tube.key_path("from"));
    b.to_m = read_point_mm(tube, tube.value("to", true), tube.key_path("to"));
    b.radius_m = 1e-3 * tube.number("radius", 0.0, 0.1, 20.0);
    if (!tube.has("radius")) tube.fail(tube.key_path("radius"), "is missing");
    tube.finish();
    const double dx = b.to_m[0] - b.from_m[0], dy = b.to_m[1] - b.from_m[1], dz = b.to_m[2] - b.from_m[2];
    if (std::sqrt(dx * dx + dy * dy + dz * dz) < 1e-3) tube.fail(tube.key_path("to"), "is within 1 mm of 'from'");
    return b;
  };
  out.airway_box_m = box("airway_box");
  out.esophagus_box_m = box("esophagus_box");
  return out;
}

std::vector<PatientMesh> read_patient_meshes(const json& list, std::string_view origin, int minor_version) {
  if (!list.is_array()) throw Error(fmt::format("{}: scene key 'patient.meshes' should be a list of meshes", origin));
  std::vector<PatientMesh> meshes;
  for (std::size_t i = 0; i < list.size(); ++i) {
    ObjectReader reader(list[i], fmt::format("patient.meshes[{}]", i), origin);
    PatientMesh mesh;
    mesh.part = reader.text("part", true);
    if (mesh.part == "airway_lumen" && minor_version < 2)
      reader.fail(reader.key_path("part"), "'airway_lumen' needs scene version 1.2 or later");
    for (const PatientMesh& earlier : meshes)
      if (earlier.part == mesh.part)
        reader.fail(reader.key_path("part"), fmt::format("'{}' is given twice", mesh.part));
    if (reader.has("file"))
      reader.fail(reader.key_path("file"),
                  "is a file reference: read the scene with load_scene_text (every eti command does), which embeds it");
    ObjectReader embedded = reader.child("embedded");
    mesh.format = embedded.text("format", true, {"obj", "stl", "ply"});
    mesh.file_name = embedded.text("file_name", false);
    try {
      mesh.bytes = base64_decode(embedded.text("base64", true));
    } catch (const Error& e) {
      embedded.fail(embedded.key_path("base64"), fmt::format("is not valid base64 ({})", e.what()));
    }
    embedded.finish();
    const std::string units = reader.text("units", false, {"m", "cm", "mm"});
    mesh.metres_per_unit = units == "m" ? 1.0 : (units == "cm" ? 1e-2 : 1e-3);
    mesh.registration = read_registration(reader, "registration");
    reader.finish();
    meshes.push_back(std::move(mesh));
  }
  return meshes;
}
}  // namespace

SceneDescription parse_scene(std::string_view json_text, std::string_view origin) {
  json document;
  try {
    document = json::parse(json_text);
  } catch (const json::parse_error& e) {
    throw Error(fmt::format("{}: scene is not valid JSON (byte {})", origin, e.byte));
  } catch (const json::out_of_range& e) {  // a number such as 1e309
    throw Error(fmt::format("{}: scene is not valid JSON ({})", origin, e.what()));
  }
  ObjectReader root(document, "", origin);
  if (root.text("format", true) != "eti-scene") root.fail("format", "should be 'eti-scene'");
  SceneDescription scene;
  scene.version = root.text("version", true);
  const SchemaVersion version = parse_schema_version(scene.version);
  if (version.major != kSceneMajor)
    throw Error(
        fmt::format("{}: scene version {} is not readable by this tool ({}.x)", origin, scene.version, kSceneMajor));
  scene.name = root.text("name", true);
  if (scene.name.empty()) root.fail("name", "is empty");
  scene.description = root.text("description", false);
  scene.seed = root.integer("seed", 1, 0, (1LL << 62));

  ObjectReader solver = root.child("solver");
  scene.solver.dt_s = solver.number("dt_s", scene.solver.dt_s, 1e-5, 0.1);
  scene.solver.substeps = static_cast<int>(solver.integer("substeps", scene.solver.substeps, 1, 10000));
  scene.solver.iterations = static_cast<int>(solver.integer("iterations", scene.solver.iterations, 1, 10000));
  scene.solver.threads = static_cast<int>(solver.integer("threads", 0, 0, 256));
  if (solver.has("gravity_m_per_s2")) {
    const json& g = solver.value("gravity_m_per_s2", true);
    if (!g.is_array() || g.size() != 3) solver.fail("solver.gravity_m_per_s2", "should be [x, y, z]");
    for (size_t i = 0; i < 3; ++i) {
      if (!g[i].is_number() || !std::isfinite(g[i].get<double>()))
        solver.fail("solver.gravity_m_per_s2", "should hold three numbers");
      scene.solver.gravity_m_per_s2[i] = g[i].get<double>();
    }
  }
  scene.solver.damping_per_s = solver.number("damping_per_s", scene.solver.damping_per_s, 0.0, 1e3);
  solver.finish();

  ObjectReader patient = root.child("patient");
  scene.patient_preset = patient.text("preset", true, {"term", "preterm"});
  scene.patient_mass_kg = patient.number("mass_kg", scene.patient_preset == "term" ? 3.5 : 1.5, 0.4, 6.0);
  if (patient.has("meshes")) {
    if (version.minor < 1) patient.fail("patient.meshes", "needs scene version 1.1 or later");
    scene.patient_meshes = read_patient_meshes(patient.value("meshes", true), origin, version.minor);
  }
  if (patient.has("landmarks_mm")) {
    if (version.minor < 1) patient.fail("patient.landmarks_mm", "needs scene version 1.1 or later");
    ObjectReader landmarks = patient.child("landmarks_mm");
    scene.patient_landmarks = read_patient_landmarks(landmarks);
    landmarks.finish();
  }
  patient.finish();

  if (root.has("difficulty")) {
    ObjectReader difficulty = root.child("difficulty");
    scene.difficulty.tongue_scale = difficulty.number("tongue_scale", 1.0, 0.5, 2.0);
    scene.difficulty.jaw_opening_scale = difficulty.number("jaw_opening_scale", 1.0, 0.3, 1.5);
    scene.difficulty.epiglottis_stiffness_scale = difficulty.number("epiglottis_stiffness_scale", 1.0, 0.1, 10.0);
    scene.difficulty.saliva = difficulty.boolean("saliva", false);
    scene.difficulty.gloss = difficulty.boolean("gloss", false);
    difficulty.finish();
  }

  if (root.has("resolution")) {
    ObjectReader resolution = root.child("resolution");
    const bool absolute = resolution.has("particle_spacing_mm"), scaled = resolution.has("spacing_scale");
    if (absolute && scaled) resolution.fail("resolution", "should give particle_spacing_mm or spacing_scale, not both");
    scene.resolution.particle_spacing_m = 1e-3 * resolution.number("particle_spacing_mm", 0.0, 0.5, 4.0);
    scene.resolution.spacing_scale = resolution.number("spacing_scale", 0.0, 0.5, 3.0);
    resolution.finish();
  }

  ObjectReader controls = root.child("controls");
  scene.head_elevation = read_control(controls, "head_elevation_deg", -10.0, 45.0);
  scene.jaw_opening = read_control(controls, "jaw_opening_deg", 0.0, 45.0);
  scene.table_angle = read_control(controls, "table_angle_deg", -45.0, 45.0);
  controls.finish();

  ObjectReader instruments = root.child("instruments");
  if (instruments.has("laryngoscope")) {
    ObjectReader reader = instruments.child("laryngoscope");
    scene.laryngoscope =
        Laryngoscope{reader.text("blade", true, {"miller-0", "miller-1"}),
                     reader.text("coupling", false, {"direct", "virtual"}), reader.text("sensor", true)};
    if (scene.laryngoscope->coupling.empty()) scene.laryngoscope->coupling = "virtual";
    reader.finish();
  }
  if (instruments.has("ett")) {
    ObjectReader reader = instruments.child("ett");
    scene.ett = EndotrachealTube{reader.number("inner_diameter_mm", 3.0, 2.0, 4.0), reader.text("sensor", true)};
    reader.finish();
  }
  if (instruments.has("suction")) {
    ObjectReader reader = instruments.child("suction");
    scene.suction = SuctionCatheter{reader.text("sensor", true)};
    reader.finish();
  }
  instruments.finish();

  if (root.has("haptics")) {
    ObjectReader reader = root.child("haptics");
    scene.haptics = Haptics{reader.text("device", true), reader.number("rate_hz", 1000.0, 100.0, 10000.0), {}};
    if (reader.has("tissue_stiffness_N_per_m")) {
      ObjectReader stiffness = reader.child("tissue_stiffness_N_per_m");
      TissueStiffness& mu = scene.haptics->tissue_stiffness;
      mu.body_N_per_m = stiffness.number("body", mu.body_N_per_m, 0.0, 1e5);
      mu.tongue_N_per_m = stiffness.number("tongue", mu.tongue_N_per_m, 0.0, 1e5);
      mu.epiglottis_N_per_m = stiffness.number("epiglottis", mu.epiglottis_N_per_m, 0.0, 1e5);
      if (stiffness.has("gum") && version.minor < 3)
        stiffness.fail(stiffness.key_path("gum"), "needs scene version 1.3 or later");
      mu.gum_N_per_m = stiffness.number("gum", mu.gum_N_per_m, 0.0, 1e5);
      stiffness.finish();
    }
    reader.finish();
  }

  static const std::vector<std::string> known_probes = {
      "blade_in_mouth",  "gum", "insertion_depth",   "blade_angles", "sightline",
      "glottic_opening", "ett", "epiglottis_contact"};
  if (root.has("probes")) {
    const json& probes = root.value("probes", true);
    if (!probes.is_array()) root.fail("probes", "should be a list of probe names");
    for (const json& probe : probes) {
      if (!probe.is_string() ||
          std::find(known_probes.begin(), known_probes.end(), probe.get<std::string>()) == known_probes.end())
        root.fail("probes", fmt::format("holds {}, not one of {}", probe.dump(), json(known_probes).dump()));
      scene.probes.push_back(probe.get<std::string>());
    }
  }
  if (root.has("recording")) {
    ObjectReader reader = root.child("recording");
    scene.recording.snapshot_every_frames = static_cast<int>(reader.integer("snapshot_every_frames", 60, 1, 1 << 20));
    scene.recording.flush_every_frames = static_cast<int>(reader.integer("flush_every_frames", 30, 1, 1 << 20));
    reader.finish();
  }
  root.finish();
  return scene;
}

std::vector<std::string> builtin_scene_names() { return {"term-default", "preterm-difficult", "term-coarse"}; }

std::string_view builtin_scene_text(std::string_view name) {
  for (const std::string& known : builtin_scene_names())
    if (known == name) return embedded_text(known + ".json");
  throw Error(fmt::format("no built-in scene '{}' (built-in: {})", name, fmt::join(builtin_scene_names(), ", ")));
}

std::string embed_mesh_files(std::string_view json_text, const std::filesystem::path& base_directory,
                             std::string_view origin) {
  json document = json::parse(json_text, nullptr, false);
  if (document.is_discarded() || !document.is_object() || !document.contains("patient") ||
      !document["patient"].is_object() || !document["patient"].contains("meshes") ||
      !document["patient"]["meshes"].is_array())
    return std::string(json_text);  // nothing to embed (parse_scene reports anything malformed)
  bool changed = false;
  json& meshes = document["patient"]["meshes"];
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    json& mesh = meshes[i];
    if (!mesh.is_object() || !mesh.contains("file")) continue;
    const std::string key = fmt::format("patient.meshes[{}].file", i);
    if (!mesh["file"].is_string()) throw Error(fmt::format("{}: scene key '{}' should be a path", origin, key));
    std::filesystem::path file(mesh["file"].get<std::string>());
    if (file.is_relative()) file = base_directory / file;
    std::string format = file.extension().string();
    if (!format.empty()) format.erase(0, 1);
    std::transform(format.begin(), format.end(), format.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (format != "obj" && format != "stl" && format != "ply")
      throw Error(
          fmt::format("{}: scene key '{}': '{}' is not an .obj, .stl or .ply file", origin, key, file.string()));
    std::string bytes;
    try {
      bytes = read_text_file(file);  // reads bytes as they are
    } catch (const Error&) {
      throw Error(fmt::format("{}: scene key '{}': cannot read '{}'", origin, key, file.string()));
    }
    mesh.erase("file");
    mesh["embedded"] = {{"format", format}, {"file_name", file.filename().string()}, {"base64", base64_encode(bytes)}};
    changed = true;
  }
  return changed ? document.dump(2) + "\n" : std::string(json_text);
}

std::string load_scene_text(std::string_view name_or_path) {
  for (const std::string& known : builtin_scene_names())
    if (known == name_or_path) return std::string(builtin_scene_text(known));
  const std::filesystem::path path(name_or_path);
  if (!std::filesystem::exists(path))
    throw Error(fmt::format("scene '{}' is neither a built-in scene nor an existing file (built-in: {})", name_or_path,
                            fmt::join(builtin_scene_names(), ", ")));
  return embed_mesh_files(read_text_file(path), path.parent_path(), path.string());
}
}  // namespace eti::schema
