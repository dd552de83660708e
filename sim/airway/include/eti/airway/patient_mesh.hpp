#pragma once
// A scene's patient mesh (schema::PatientMesh: a file's bytes, units, registration) turned into a part replacement
// in the anatomy frame, and a scene's patient landmarks put in place of the preset's.
#include "eti/airway/anatomy.hpp"
#include "eti/schema/scene.hpp"

namespace eti::airway {
/// Parses the embedded file, converts to metres and applies the registration (p_anatomy = units * (R p + t)). A mesh
/// wound consistently inward (negative volume: some exporters flip the winding) is turned outward; every other defect
/// is left for build_anatomy to report. Throws eti::Error naming the file for an unknown part label or an unreadable
/// file.
PartReplacement read_patient_mesh(const schema::PatientMesh& patient_mesh);

/// Puts a scene's patient landmarks in place of the preset's: each given point, the glottis centre as the mean of
/// given glottis points, an outcome box as the tube segment's box (long axis from -> to, half widths the radius).
void apply_patient_landmarks(Landmarks& landmarks, const schema::PatientLandmarks& patient);
}  // namespace eti::airway
