// The synthetic operator's skill: the three presets, parameter files, range checks and the per-subject style drawn
// from a seed. Sources of every preset value: recorder/OPERATOR.md.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <variant>

#include "eti/common/error.hpp"
#include "eti/recorder/synthetic_operator.hpp"

namespace eti::recorder {
namespace {
void require(bool ok, const std::string& what) {
  if (!ok) throw Error("operator parameters: " + what);
}

// The fields a parameter file may set, by name.
using Field = std::variant<double OperatorSkill::*, int OperatorSkill::*>;
const std::vector<std::pair<std::string, Field>>& skill_fields() {
  static const std::vector<std::pair<std::string, Field>> fields = {
      {"speed", &OperatorSkill::speed},
      {"tremor_m", &OperatorSkill::tremor_m},
      {"tremor_rad", &OperatorSkill::tremor_rad},
      {"wander_rad", &OperatorSkill::wander_rad},
      {"rocking_amplitude_rad", &OperatorSkill::rocking_amplitude_rad},
      {"yaw_rocking_amplitude_rad", &OperatorSkill::yaw_rocking_amplitude_rad},
      {"rocking_count", &OperatorSkill::rocking_count},
      {"repositions", &OperatorSkill::repositions},
      {"gum_pivot", &OperatorSkill::gum_pivot},
      {"head_angle_deg", &OperatorSkill::head_angle_deg},
      {"esophageal_miss_chance", &OperatorSkill::esophageal_miss_chance},
      {"attempts", &OperatorSkill::attempts},
      {"tube_retries", &OperatorSkill::tube_retries},
      {"ett_speed_m_per_s", &OperatorSkill::ett_speed_m_per_s},
      {"scope_rate_hz", &OperatorSkill::scope_rate_hz},
      {"glottic_view", &OperatorSkill::glottic_view},
      {"overshoot_m", &OperatorSkill::overshoot_m},
      {"slips_per_attempt", &OperatorSkill::slips_per_attempt},
      {"tube_ready_s", &OperatorSkill::tube_ready_s},
      {"style_spread", &OperatorSkill::style_spread},
  };
  return fields;
}

void set_field(OperatorSkill& skill, const Field& field, const nlohmann::json& value) {
  if (const auto* real = std::get_if<double OperatorSkill::*>(&field))
    skill.*(*real) = value.get<double>();
  else
    skill.*std::get<int OperatorSkill::*>(field) = value.get<int>();
}
}  // namespace

void check_skill(const OperatorSkill& s) {
  require(s.speed > 0 && s.speed <= 5, "speed must be in (0, 5]");
  require(s.tremor_m >= 0 && s.tremor_m <= 0.01, "tremor_m must be in [0, 0.01]");
  require(s.tremor_rad >= 0 && s.tremor_rad <= 0.1, "tremor_rad must be in [0, 0.1]");
  require(s.wander_rad >= 0 && s.wander_rad <= 0.2, "wander_rad must be in [0, 0.2]");
  require(s.rocking_amplitude_rad >= 0 && s.rocking_amplitude_rad <= 0.5, "rocking_amplitude_rad must be in [0, 0.5]");
  require(s.yaw_rocking_amplitude_rad >= 0 && s.yaw_rocking_amplitude_rad <= 0.5,
          "yaw_rocking_amplitude_rad must be in [0, 0.5]");
  require(s.rocking_count >= 0 && s.rocking_count <= 20, "rocking_count must be in [0, 20]");
  require(s.repositions >= 0 && s.repositions <= 20, "repositions must be in [0, 20]");
  require(s.gum_pivot >= 0 && s.gum_pivot <= 1, "gum_pivot must be in [0, 1]");
  require(s.head_angle_deg >= 0 && s.head_angle_deg <= 30, "head_angle_deg must be in [0, 30]");
  require(s.esophageal_miss_chance >= 0 && s.esophageal_miss_chance <= 1, "esophageal_miss_chance must be in [0, 1]");
  require(s.attempts >= 1 && s.attempts <= 10, "attempts must be in [1, 10]");
  require(s.tube_retries >= 0 && s.tube_retries <= 5, "tube_retries must be in [0, 5]");
  require(s.ett_speed_m_per_s > 0.001 && s.ett_speed_m_per_s <= 0.5, "ett_speed_m_per_s must be in (0.001, 0.5]");
  require(s.glottic_view >= 0 && s.glottic_view <= 1, "glottic_view must be in [0, 1]");
  require(s.scope_rate_hz >= 75 && s.scope_rate_hz <= 120, "scope_rate_hz must be in [75, 120] (EM tracker rates)");
  require(s.overshoot_m >= 0 && s.overshoot_m <= 0.03, "overshoot_m must be in [0, 0.03]");
  require(s.slips_per_attempt >= 0 && s.slips_per_attempt <= 5, "slips_per_attempt must be in [0, 5]");
  require(s.tube_ready_s >= 0 && s.tube_ready_s <= 120, "tube_ready_s must be in [0, 120]");
  require(s.style_spread >= 0 && s.style_spread <= 2, "style_spread must be in [0, 2]");
}

OperatorSkill operator_preset(const std::string& name) {
  OperatorSkill s;
  s.preset = name;
  if (name == "novice") {
    s.speed = 0.7, s.tremor_m = 0.001, s.tremor_rad = 0.006, s.wander_rad = 0.02, s.rocking_amplitude_rad = 0.12;
    s.yaw_rocking_amplitude_rad = 0.12, s.rocking_count = 5, s.repositions = 3, s.gum_pivot = 0.95;
    s.head_angle_deg = 6, s.esophageal_miss_chance = 0.3, s.attempts = 3, s.ett_speed_m_per_s = 0.22;
    s.glottic_view = 0.35, s.overshoot_m = 0.02, s.slips_per_attempt = 1.0, s.tube_ready_s = 10;
  } else if (name == "intermediate") {
    // the defaults
  } else if (name == "expert") {
    s.speed = 1.0, s.tremor_m = 0.0003, s.tremor_rad = 0.002, s.wander_rad = 0.015, s.rocking_amplitude_rad = 0.048;
    s.yaw_rocking_amplitude_rad = 0.07, s.rocking_count = 3, s.repositions = 0, s.gum_pivot = 0.4;
    s.head_angle_deg = 18, s.esophageal_miss_chance = 0.03, s.attempts = 1, s.ett_speed_m_per_s = 0.17;
    s.glottic_view = 0.7, s.overshoot_m = 0.012, s.slips_per_attempt = 0.3, s.tube_ready_s = 8;
  } else {
    throw Error(fmt::format("unknown operator preset '{}' (novice, intermediate, expert)", name));
  }
  return s;
}

OperatorSkill read_operator_parameters(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("cannot read operator parameters {}", path.string()));
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not JSON: {}", path.string(), e.what()));
  }
  if (!json.is_object()) throw Error(fmt::format("{}: expected a JSON object", path.string()));
  OperatorSkill s = operator_preset(json.value("preset", std::string("intermediate")));
  try {
    for (const auto& [key, value] : json.items()) {
      if (key == "preset") continue;
      const auto& fields = skill_fields();
      const auto named = std::find_if(fields.begin(), fields.end(), [&](const auto& f) { return f.first == key; });
      if (named == fields.end()) throw Error(fmt::format("{}: unknown operator parameter '{}'", path.string(), key));
      set_field(s, named->second, value);
    }
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: {}", path.string(), e.what()));
  }
  s.preset = "file:" + path.filename().string();
  check_skill(s);
  return s;
}

OperatorSkill subject_skill(const OperatorSkill& preset, std::uint64_t seed) {
  check_skill(preset);
  OperatorSkill s = preset;
  const double spread = preset.style_spread;
  if (spread == 0.0) return s;
  // A stream of its own, so that the style does not shift the trial's other draws.
  std::mt19937_64 rng(seed ^ 0x5eedc0ffee15bad5ull);
  std::normal_distribution<double> normal(0.0, 1.0);
  // Spreads between the seed's subjects (table 5.5, condition (2): SD / mean of the feature each field drives).
  const auto scaled = [&](double value, double sigma) { return value * std::exp(spread * sigma * normal(rng)); };
  const auto shifted = [&](double value, double sd, double lo, double hi) {
    return std::clamp(value + spread * sd * normal(rng), lo, hi);
  };
  const auto count = [&](int value, double sd) {
    return std::max(0, static_cast<int>(std::lround(value + spread * sd * normal(rng))));
  };
  s.speed = std::min(5.0, scaled(s.speed, 0.2));  // time: 6.8 / 28.6
  s.tube_ready_s = std::min(120.0, scaled(s.tube_ready_s, 0.3));
  s.gum_pivot = std::min(1.0, scaled(s.gum_pivot, 0.8));      // gum force mean: 1.4 / 1.8 (less once clamped at 1)
  s.glottic_view = shifted(s.glottic_view, 0.13, 0.1, 0.98);  // glottic opening: 13 %
  s.head_angle_deg = shifted(s.head_angle_deg, 7.6, 0.0, 30.0);
  s.ett_speed_m_per_s = std::clamp(scaled(s.ett_speed_m_per_s, 0.3), 0.002, 0.5);  // ETT velocity max: 5.7 / 18.5
  s.rocking_amplitude_rad = std::min(0.5, scaled(s.rocking_amplitude_rad, 0.13));  // pitch rocking: 0.67 / 5.2
  s.yaw_rocking_amplitude_rad = std::min(0.5, scaled(s.yaw_rocking_amplitude_rad, 0.18));  // yaw: 1.0 / 5.5
  s.rocking_count = std::min(20, count(s.rocking_count, 1.5));                             // pitch peaks: 1.9
  s.repositions = std::min(20, count(s.repositions, 0.8));
  s.overshoot_m = shifted(s.overshoot_m, 0.005, 0.0, 0.03);  // depth max: 0.55 cm
  check_skill(s);
  return s;
}
}  // namespace eti::recorder
