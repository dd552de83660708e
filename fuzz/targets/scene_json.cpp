// Scene JSON (data-schema/scene-v1.md) as `eti validate SCENE.json` and `eti scene check` read it: the strict
// parse_scene, then every embedded patient mesh read into its part replacement (mesh file, units, registration).
#include "eti/airway/patient_mesh.hpp"
#include "eti/common/error.hpp"
#include "eti/schema/scene.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const eti::schema::SceneDescription scene = eti::schema::parse_scene(eti::fuzz::as_text(data, size), "fuzz.json");
    for (const eti::schema::PatientMesh& mesh : scene.patient_meshes) eti::airway::read_patient_mesh(mesh);
  } catch (const eti::Error&) {
    // a clear error is the right outcome for a bad scene
  }
  return 0;
}
