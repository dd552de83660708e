#pragma once
// A scene's patient mesh (schema::PatientMesh: a file's bytes, units, registration) turned into a part replacement
// in the anatomy frame.
#include "eti/airway/anatomy.hpp"
#include "eti/schema/scene.hpp"

namespace eti::airway {
/// Parses the embedded file, converts to metres and applies the registration (p_anatomy = units * (R p + t)). A mesh
/// wound consistently inward (negative volume: some exporters flip the winding) is turned outward; every other defect
/// is left for build_anatomy to report. Throws eti::Error naming the file for an unknown part label or an unreadable
/// file.
PartReplacement read_patient_mesh(const schema::PatientMesh& patient_mesh);
}  // namespace eti::airway
