// The generated event and outcome enums against the schema JSON the validator reads at run time.
#include "eti/schema/log_enums.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "eti/schema/trial_log.hpp"

namespace es = eti::schema;

namespace {
nlohmann::json schema_enum(const char* key) {
  return nlohmann::json::parse(es::embedded_text("trial-log-v1.json")).at("enums").at(key);
}
}  // namespace

TEST(LogEnums, EveryEventKindOfTheSchemaHasItsCodeAndName) {
  const nlohmann::json kinds = schema_enum("event_kind");
  ASSERT_EQ(kinds.size(), 15u);
  for (const auto& [code_text, name] : kinds.items()) {
    const std::int64_t code = std::stoll(code_text);
    const auto kind = es::event_kind_from_code(code);
    ASSERT_TRUE(kind.has_value()) << code;
    EXPECT_EQ(es::code(*kind), code);
    EXPECT_EQ(es::name(*kind), name.get<std::string>());
    EXPECT_EQ(es::event_kind_from_name(name.get<std::string>()), kind);
  }
  EXPECT_EQ(es::code(es::EventKind::ett_placed), 13);
  EXPECT_EQ(es::code(es::EventKind::outcome), 14);
}

TEST(LogEnums, EveryOutcomeOfTheSchemaHasItsCodeAndName) {
  const nlohmann::json outcomes = schema_enum("outcome");
  std::set<std::string> names;
  for (const auto& [code_text, name] : outcomes.items()) {
    const auto outcome = es::outcome_from_code(std::stoll(code_text));
    ASSERT_TRUE(outcome.has_value()) << code_text;
    EXPECT_EQ(es::name(*outcome), name.get<std::string>());
    EXPECT_EQ(es::outcome_from_name(name.get<std::string>()), outcome);
    names.insert(name.get<std::string>());
  }
  EXPECT_EQ(names, (std::set<std::string>{"none", "trachea", "esophagus", "aborted"}));
}

TEST(LogEnums, CodesAndNamesTheSchemaDoesNotDeclareAreNotValues) {
  for (const std::int64_t code : {-1LL, 15LL, 1000LL, 1LL << 40})
    EXPECT_FALSE(es::event_kind_from_code(code).has_value()) << code;
  EXPECT_FALSE(es::outcome_from_code(4).has_value());
  EXPECT_FALSE(es::outcome_from_code(-1).has_value());
  EXPECT_FALSE(es::outcome_from_name("Trachea").has_value());
  EXPECT_FALSE(es::event_kind_from_name("").has_value());
}
