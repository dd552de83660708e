// The generated probe table against the schema JSON the validator and the writer read at run time.
#include "eti/schema/log_probes.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "eti/schema/trial_log.hpp"

namespace es = eti::schema;

namespace {
// The schema's probes/ datasets along 'frames', in declaration order.
std::vector<nlohmann::json> schema_frame_probes() {
  const nlohmann::json schema = nlohmann::json::parse(es::embedded_text("trial-log-v1.json"));
  std::vector<nlohmann::json> probes;
  for (const nlohmann::json& group : schema.at("groups")) {
    if (group.at("path") != "probes") continue;
    for (const nlohmann::json& dataset : group.at("datasets"))
      if (dataset.at("shape").at(0) == "frames") probes.push_back(dataset);
  }
  return probes;
}

std::string dtype_text(es::ProbeDtype dtype) {
  switch (dtype) {
    case es::ProbeDtype::f64:
      return "f64";
    case es::ProbeDtype::i32:
      return "i32";
    case es::ProbeDtype::u8:
      return "u8";
  }
  return "?";
}
}  // namespace

TEST(LogProbes, TheTableHoldsEverySchemaProbeInOrderWithWidthDtypeUnitsAndCoupling) {
  const std::vector<nlohmann::json> probes = schema_frame_probes();
  ASSERT_EQ(probes.size(), es::kProbeCount);
  for (std::size_t i = 0; i < probes.size(); ++i) {
    const es::ProbeInfo& entry = es::kProbes[i];
    const nlohmann::json& shape = probes[i].at("shape");
    EXPECT_EQ(es::index(entry.id), i);
    EXPECT_EQ(entry.name, probes[i].at("name").get<std::string>());
    EXPECT_EQ(entry.width, shape.size() == 2 ? shape[1].get<std::size_t>() : 1u) << entry.name;
    EXPECT_EQ(dtype_text(entry.dtype), probes[i].at("dtype").get<std::string>()) << entry.name;
    EXPECT_EQ(entry.units, probes[i].at("units").get<std::string>()) << entry.name;
    EXPECT_EQ(entry.virtual_coupling_only, probes[i].value("coupling", "") == "virtual") << entry.name;
    EXPECT_EQ(es::probe_from_name(entry.name), entry.id);
  }
}

TEST(LogProbes, KnownEntriesHaveTheirSchemaValues) {
  EXPECT_EQ(es::kProbeCount, 17u);
  EXPECT_EQ(es::direct_probe_count(), 13u);
  EXPECT_EQ(es::info(es::Probe::ett_tip_velocity_m_per_s).width, 3u);
  EXPECT_EQ(es::info(es::Probe::ett_tip_velocity_m_per_s).units, "m/s");
  EXPECT_EQ(es::info(es::Probe::sightline_label).dtype, es::ProbeDtype::i32);
  EXPECT_TRUE(es::info(es::Probe::gum_force_N).virtual_coupling_only);
  EXPECT_FALSE(es::info(es::Probe::blade_in_mouth).virtual_coupling_only);
}

TEST(LogProbes, NamesOutsideTheTableAreNoProbe) {
  EXPECT_FALSE(es::probe_from_name("labels").has_value());  // probes/labels is not per frame
  EXPECT_FALSE(es::probe_from_name("gum_force").has_value());
  EXPECT_FALSE(es::probe_from_name("").has_value());
}
