#pragma once
// The scene description (data-schema/scene-v1.md): JSON text read strictly into a typed struct. Unknown keys,
// wrong types and impossible values are one-line errors naming the key.
#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace eti::schema {

inline constexpr int kSceneMajor = 1;
inline constexpr int kSceneMinor = 3;  // 1.1: patient.meshes; 1.2: the airway_lumen patient mesh; 1.3: gum stiffness

struct SolverSettings {
  double dt_s = 1.0 / 60.0;
  int substeps = 8;
  int iterations = 2;
  int threads = 0;  // 0 = all cores; results are bit-identical at any count
  std::array<double, 3> gravity_m_per_s2 = {0.0, 0.0, -9.81};
  double damping_per_s = 0.5;
};

struct ControlRange {
  double min_deg = 0;
  double max_deg = 0;
  double initial_deg = 0;
};

struct Difficulty {
  double tongue_scale = 1.0;
  double jaw_opening_scale = 1.0;
  double epiglottis_stiffness_scale = 1.0;
  bool saliva = false;
  bool gloss = false;
};

struct Laryngoscope {
  std::string blade;     // miller-0 | miller-1
  std::string coupling;  // direct | virtual
  std::string sensor;
};

struct EndotrachealTube {
  double inner_diameter_mm = 3.0;
  std::string sensor;
};

struct SuctionCatheter {
  std::string sensor;
};

/// The stiffness of each tissue type, N/m: one value per tissue, used by every force that tissue exerts. Body,
/// tongue, epiglottis: mu of the haptic soft force (seed eq. 3.2), the force per metre that a contacting particle of
/// that tissue is pushed from its rest position. Gum: the upper gums as a linear spring, the force per metre of the
/// blade's penetration, in the gum-force probe and in the haptic soft force.
struct TissueStiffness {
  double body_N_per_m = 150.0;        // face, oral cavity, pharynx and larynx walls
  double tongue_N_per_m = 100.0;      // the softest
  double epiglottis_N_per_m = 300.0;  // cartilage: stiffer
  double gum_N_per_m = 1000.0;        // the seed's gum forces at a few mm of penetration (scene-v1.md)
};

struct Haptics {
  std::string device;  // logging (offline) | the name of a device driver
  double rate_hz = 1000.0;
  TissueStiffness tissue_stiffness;
};

/// How finely the soft bodies are sampled (never what is built: the same bodies, constraints and shapes at any
/// setting). At most one of the two keys; neither: the preset's lattice (term 1.4 mm, preterm 1.2 mm).
struct Resolution {
  double particle_spacing_m = 0.0;  // absolute lattice spacing; 0 = not given
  double spacing_scale = 0.0;       // multiplies the preset's spacing; 0 = not given
};

struct Recording {
  int snapshot_every_frames = 60;
  int flush_every_frames = 30;
};

/// A patient-specific surface mesh in place of one procedural part (scene-v1.md, "Patient meshes"). In a scene read
/// by parse_scene the file's bytes are embedded in the text (load_scene_text does that), so a log's scene is whole.
struct PatientMesh {
  std::string part;               // a part label ("tongue", "mandible", ...) or "airway_lumen" (checked at build)
  std::string file_name;          // the file it came from (messages only)
  std::string format;             // obj | stl | ply
  std::string bytes;              // the file's content
  double metres_per_unit = 1e-3;  // units: m 1, cm 1e-2, mm 1e-3 (the default: ITK-SNAP and 3D Slicer write mm)
  /// Rigid transform from file coordinates to the anatomy frame, row-major 4x4, translation in the file's units.
  std::array<double, 16> registration = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
};

/// Landmarks of a patient's anatomy in place of the preset's (scene-v1.md, "Patient landmarks"), in the anatomy frame,
/// converted to metres. Each is optional; the outcome boxes are given as a tube segment (from, to, radius).
struct PatientLandmarks {
  using Point = std::array<double, 3>;
  struct TubeBox {
    Point from_m{}, to_m{};
    double radius_m = 0.0;
  };
  std::optional<std::array<Point, 3>> glottis_points_m;  // anterior commissure, left and right vocal processes
  std::optional<Point> epiglottis_tip_m, uvula_tip_m, mouth_entry_m, upper_gum_m;
  std::optional<TubeBox> airway_box_m, esophagus_box_m;
};

struct SceneDescription {
  std::string version;
  std::string name;
  std::string description;
  long long seed = 1;
  SolverSettings solver;
  std::string patient_preset;  // term | preterm
  double patient_mass_kg = 3.5;
  std::vector<PatientMesh> patient_meshes;  // empty: the procedural anatomy throughout
  PatientLandmarks patient_landmarks;       // all empty: the preset's landmarks
  Difficulty difficulty;
  Resolution resolution;
  ControlRange head_elevation, jaw_opening, table_angle;
  std::optional<Laryngoscope> laryngoscope;
  std::optional<EndotrachealTube> ett;
  std::optional<SuctionCatheter> suction;
  std::optional<Haptics> haptics;
  std::vector<std::string> probes;
  Recording recording;
};

/// The scene's tissue stiffness: its haptics block's, or the defaults when it has none.
inline TissueStiffness tissue_stiffness(const SceneDescription& scene) {
  return scene.haptics ? scene.haptics->tissue_stiffness : TissueStiffness{};
}

/// Parses and checks a scene description; `origin` names the source in messages. Throws eti::Error.
SceneDescription parse_scene(std::string_view json_text, std::string_view origin);

/// The scenes shipped with the tool, embedded at build time ("term-default", "preterm-difficult").
std::vector<std::string> builtin_scene_names();
std::string_view builtin_scene_text(std::string_view name);

/// Replaces every `patient.meshes[i].file` (a path, relative to `base_directory` unless absolute) by `embedded`
/// (format, file name, base64 content). Text without file references is returned unchanged. Throws eti::Error naming
/// the key for a missing or unreadable file or an unknown extension.
std::string embed_mesh_files(std::string_view json_text, const std::filesystem::path& base_directory,
                             std::string_view origin);

/// A scene argument as users give it: a built-in name or a path to a .json file. Returns the text, with the files
/// it names embedded (embed_mesh_files), so the text alone rebuilds the scene.
std::string load_scene_text(std::string_view name_or_path);
}  // namespace eti::schema
