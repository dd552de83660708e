#pragma once
// The simulator State of each frame of a trial log, re-simulated from the log's scene text and logged inputs with
// trial::advance (the same feed as `eti replay --verify`), for the views (eti render, eti view).
#include <filesystem>
#include <memory>

#include "eti/replay/state_source.hpp"

namespace eti::cli {
/// Opens `log` for re-simulation; throws eti::Error when its scene cannot be simulated here.
std::unique_ptr<render::StateSource> open_replayed_states(const std::filesystem::path& log, int threads = 1);
}  // namespace eti::cli
