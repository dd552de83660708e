#pragma once
// The meta attributes every streamed test log needs (the schema requires them all).
#include <cstdint>
#include <string>

#include "eti/schema/trial_log_writer.hpp"

namespace eti::test {
inline schema::Attributes writer_meta(const std::string& trial_id, const std::string& subject_id, double dt_s) {
  return {{"trial_id", trial_id},
          {"subject_id", subject_id},
          {"session_id", std::string("A")},
          {"condition", std::string("term")},
          {"tool_version", std::string("test")},
          {"git_hash", std::string("test")},
          {"build_flags", std::string("test")},
          {"start_utc", std::string("2026-01-01T00:00:00Z")},
          {"seed", std::int64_t{3}},
          {"dt_s", dt_s},
          {"substeps", std::int64_t{4}},
          {"iterations", std::int64_t{1}},
          {"threads", std::int64_t{1}},
          {"input_source", std::string("synthetic:test")},
          {"scene_name", std::string("test")}};
}
}  // namespace eti::test
