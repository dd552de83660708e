#pragma once
// Where the views get the simulator State of a logged frame. The log keeps no per-frame soft-body state outside its
// snapshots, so a source re-simulates the trial from the log's scene and inputs (the recorder's replay; the CLI
// plugs it in, eti_replay does not depend on the recorder). The views skin the anatomy from the state's clusters,
// draw the ETT along its particles and the saliva particles.
#include <cstddef>
#include <filesystem>
#include <functional>
#include <memory>

#include "eti/sim/state.hpp"

namespace eti::render {

class StateSource {
 public:
  virtual ~StateSource() = default;
  /// The state at the end of `frame` (0-based, < the log's frame count). Asking in increasing order steps forward;
  /// an earlier frame may re-simulate from the start. The reference stays valid until the next call. Throws
  /// eti::Error when the trial cannot be re-simulated.
  virtual const sim::State& state_at(std::size_t frame) = 0;
};

/// Opens a source for a trial log (throws eti::Error naming why it cannot).
using StateSourceFactory = std::function<std::unique_ptr<StateSource>(const std::filesystem::path& log)>;
}  // namespace eti::render
