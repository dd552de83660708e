#pragma once
// The labelled anatomical parts of the ETI scene. Every render mesh carries its part as the triangle label
// (geometry::MeshData::triangle_labels holds static_cast<int32_t>(Part)), so a ray cast names what it hits.
#include <cstdint>
#include <optional>
#include <string_view>

namespace eti::airway {
enum class Part : std::int32_t {
  skull = 0,    // skull and maxilla (bone, head frame)
  upper_gums,   // maxillary alveolar ridge (rigid, head frame): what the blade must not lever on
  mandible,     // lower jaw (bone, mandible frame)
  neck,         // cervical spine (bone, table frame)
  body_tissue,  // face, lips, oral cavity, pharynx and larynx walls (soft, clusters)
  tongue,       // separate soft body (its own clusters, springs to the mouth floor)
  epiglottis,   // leaf at the laryngeal inlet (soft, own extra cluster)
  vallecula,    // pocket between tongue base and epiglottis (skinned with the tissue)
  uvula,        // soft palate tip (skinned with the tissue)
  glottis,      // vocal cords around the glottic opening (skinned with the tissue)
  trachea,      // below the glottis (skinned with the tissue)
  esophagus,    // behind the larynx (skinned with the tissue)
  count
};
inline constexpr int kPartCount = static_cast<int>(Part::count);

/// "skull", "upper_gums", "mandible", "neck", "body_tissue", "tongue", "epiglottis", "vallecula", "uvula",
/// "glottis", "trachea", "esophagus".
std::string_view part_label(Part part);
/// Label of a triangle label value; "unknown" for values outside the enum (e.g. -1).
std::string_view part_label(std::int32_t label_value);
std::optional<Part> part_from_label(std::string_view label);
}  // namespace eti::airway
