// data-schema/features-v1.json (the machine-readable definitions) agrees with the code: version, columns in
// order with their units and labels, and the default parameters.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "eti/common/atomic_file.hpp"
#include "eti/features/features.hpp"

namespace eti::features {
namespace {
nlohmann::json spec() { return nlohmann::json::parse(read_text_file(ETI_SOURCE_DIR "/data-schema/features-v1.json")); }

TEST(FeaturesSpec, VersionAndColumnsMatchTheCode) {
  const nlohmann::json json = spec();
  EXPECT_EQ(json["version"], std::string(kFeaturesVersion));
  ASSERT_EQ(json["columns"].size(), kFeatureCount);
  for (std::size_t i = 0; i < kFeatureCount; ++i) {
    EXPECT_EQ(json["columns"][i]["name"], std::string(kFeatureColumns[i].name)) << i;
    EXPECT_EQ(json["columns"][i]["unit"], std::string(kFeatureColumns[i].unit)) << i;
    EXPECT_FALSE(json["columns"][i]["definition"].get<std::string>().empty());
    const std::string label = json["columns"][i]["label"].get<std::string>();
    EXPECT_FALSE(label.empty()) << i;
    EXPECT_NE(label, std::string(kFeatureColumns[i].name)) << i;  // words for people, not the column name
  }
  const auto& ids = json["output"]["id_columns"];
  ASSERT_EQ(ids.size(), kIdColumns.size());
  for (std::size_t i = 0; i < kIdColumns.size(); ++i) EXPECT_EQ(ids[i], std::string(kIdColumns[i]));
}

TEST(FeaturesSpec, DefaultParametersMatchTheCode) {
  const nlohmann::json json = spec();
  const auto& p = json["parameters"];
  const FeatureParameters defaults;
  EXPECT_EQ(p["peak_prominence_deg"]["value"], defaults.peak_prominence_deg);
  EXPECT_EQ(p["wavelet_daubechies_coefficients"]["value"], defaults.wavelet.daubechies_coefficients);
  EXPECT_EQ(p["attempt_min_duration_s"]["value"], defaults.attempt_min_duration_s);
  EXPECT_EQ(p["attempt_min_gap_s"]["value"], defaults.attempt_min_gap_s);
  EXPECT_EQ(p["ett_attempt_min_duration_s"]["value"], defaults.ett_attempt_min_duration_s);
  EXPECT_EQ(p["ett_attempt_min_gap_s"]["value"], defaults.ett_attempt_min_gap_s);
  EXPECT_EQ(p["slip_debounce_s"]["value"], defaults.slip_debounce_s);
  EXPECT_EQ(p["duration_tolerance_s"]["value"], kDurationTolerance_s);
  EXPECT_EQ(p["wavelet"]["value"], "db4");
  EXPECT_EQ(p["wavelet_noise_estimate"]["value"], "per_level");
  EXPECT_EQ(defaults.wavelet.noise, NoiseEstimate::per_level);
}
}  // namespace
}  // namespace eti::features
