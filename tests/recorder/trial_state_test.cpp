// The trial layer's Model/State split: a TrialState is a value that advance() steps with a shared TrialModel. A copy
// of a mid-trial state continues as the original does, one model serves two trials stepping independently, and a
// snapshot restores the state field by field.
#include <gtest/gtest.h>

#include <map>
#include <optional>

#include "eti/airway/scene.hpp"
#include "eti/recorder/capsule_pusher.hpp"
#include "eti/recorder/latest_samples.hpp"
#include "eti/recorder/logged_inputs.hpp"
#include "eti/recorder/record.hpp"
#include "eti/recorder/simulation_factory.hpp"
#include "eti/recorder/state_serialization.hpp"
#include "eti/recorder/synthetic_operator.hpp"
#include "eti/recorder/trial_snapshot.hpp"
#include "eti/schema/scene.hpp"
#include "eti/schema/trial_log_reader.hpp"
#include "eti/trial/advance.hpp"
#include "pusher_input.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
using trial::FrameRecord;
using trial::TrialState;

// The newest sample of every sensor at each frame of a recorded trial, as the frame inputs advance() reads.
class LoggedFeed {
 public:
  explicit LoggedFeed(const std::filesystem::path& log) {
    const schema::TrialLogReader file(log);
    const std::size_t frames = file.frame_ticks().size();
    recorder::LoggedInputs inputs = recorder::read_logged_inputs(file, frames);
    recorder::LatestSamples latest(inputs.sensors.size());
    for (const auto& consumed : inputs.consumed) {
      latest.take_frame(consumed);
      std::vector<std::optional<recorder::SensorSample>>& row = samples_.emplace_back();
      for (const recorder::SensorSample* sample : latest.latest())
        row.push_back(sample ? std::optional(*sample) : std::nullopt);
    }
    sensors_ = std::move(inputs.sensors);
  }
  std::size_t frames() const { return samples_.size(); }
  // Valid while this feed lives (the hand activation points into it).
  trial::FrameInputs at(const trial::TrialModel& model, std::size_t tick) {
    pointers_.clear();
    for (const auto& sample : samples_.at(tick)) pointers_.push_back(sample ? &*sample : nullptr);
    return recorder::frame_inputs(recorder::bind_sensors(model, sensors_), pointers_);
  }

 private:
  std::vector<recorder::SensorInfo> sensors_;
  std::vector<std::vector<std::optional<recorder::SensorSample>>> samples_;
  std::vector<const recorder::SensorSample*> pointers_;
};

std::string coarse_scene_text() {
  return schema::load_scene_text(std::string(ETI_SOURCE_DIR) + "/scenes/term-coarse.json");
}

// An expert trial on the coarse term airway (virtual coupling, haptics): its log and the frames it recorded.
struct RecordedTrial {
  std::filesystem::path log;
  std::vector<FrameRecord> frames;
};
RecordedTrial record_expert(const std::filesystem::path& path, int frames) {
  const std::string scene_text = coarse_scene_text();
  auto simulation = recorder::make_simulation(scene_text);
  const auto skill = recorder::operator_preset("expert");
  const airway::AirwayScene scene = airway::build_airway_scene(schema::parse_scene(scene_text, "scene"));
  recorder::SyntheticOperator source(recorder::make_operator_scene(scene, skill), skill, 5);
  recorder::RecordOptions options;
  options.scene_text = scene_text;
  options.max_duration_s = frames / 60.0;
  RecordedTrial trial;
  options.on_frame = [&](const FrameRecord& record, const recorder::Simulation&) { trial.frames.push_back(record); };
  trial.log = recorder::record_trial(path, *simulation, source, options).path;
  return trial;
}

void expect_same_frame(const FrameRecord& a, const FrameRecord& b) {
  ASSERT_EQ(a.tick, b.tick);
  EXPECT_EQ(a.state_hash, b.state_hash) << "frame " << a.tick;
  EXPECT_EQ(a.probes, b.probes) << "frame " << a.tick;
  ASSERT_EQ(a.haptic.size(), b.haptic.size()) << "frame " << a.tick;
  for (std::size_t i = 0; i < a.haptic.size(); ++i) EXPECT_EQ(a.haptic[i].force_N, b.haptic[i].force_N) << a.tick;
  ASSERT_EQ(a.instruments.size(), b.instruments.size());
  ASSERT_TRUE(a.instruments[0].proxy && b.instruments[0].proxy);
  EXPECT_EQ(a.instruments[0].proxy->position, b.instruments[0].proxy->position) << "frame " << a.tick;
}

class TrialLayer : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<test::TempDir>();
    recorded_ = std::make_unique<RecordedTrial>(record_expert(*dir_ / "expert.h5", kFrames));
    model_ = trial::make_trial_model(coarse_scene_text());
  }
  static void TearDownTestSuite() {
    recorded_.reset();
    dir_.reset();
  }
  // Steps `state` from its frame to `until` (exclusive) with the recorded inputs.
  static std::vector<FrameRecord> run(TrialState& state, std::size_t until, trial::TrialWorkspace& workspace,
                                      LoggedFeed& feed, int threads = 1) {
    sim::ExecutionOptions options;
    options.threads = threads;
    options.compute_residuals = false;
    std::vector<FrameRecord> records;
    while (state.engine.frame < until)
      records.push_back(trial::advance(*model_, state, feed.at(*model_, state.engine.frame), options, workspace));
    return records;
  }
  static constexpr int kFrames = 420;  // the expert's blade is in the mouth from frame 359 on
  static inline std::unique_ptr<test::TempDir> dir_;
  static inline std::unique_ptr<RecordedTrial> recorded_;
  static inline std::shared_ptr<const trial::TrialModel> model_;
};

TEST_F(TrialLayer, AdvanceReproducesTheRecordedFrames) {
  LoggedFeed feed(recorded_->log);
  ASSERT_EQ(feed.frames(), static_cast<std::size_t>(kFrames));
  TrialState state = model_->initial_state();
  trial::TrialWorkspace workspace;
  const std::vector<FrameRecord> frames = run(state, kFrames, workspace, feed);
  ASSERT_EQ(frames.size(), recorded_->frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) expect_same_frame(frames[i], recorded_->frames[i]);
  EXPECT_EQ(frames.back().probes[0][0], 1.0) << "the blade is in the mouth at the end";
  EXPECT_EQ(state.rigid->next_haptic_tick, 7001u) << "the haptic loop ran at 1 kHz over 7 s";
}

// A copy taken mid-trial (the blade in the mouth) and advanced with the original's workspace: the workspace rebuilds
// its caches from whichever state it is given, and both trials give the recorded frames.
TEST_F(TrialLayer, ACopyOfAMidTrialStateContinuesAsTheOriginal) {
  LoggedFeed feed(recorded_->log);
  TrialState original = model_->initial_state();
  trial::TrialWorkspace workspace;
  run(original, 380, workspace, feed);
  ASSERT_EQ(recorded_->frames.at(379).probes[0][0], 1.0) << "the blade is in the mouth at the copy";
  TrialState copy = original;
  EXPECT_TRUE(copy == original);
  sim::ExecutionOptions options;
  for (std::size_t tick = 380; tick < kFrames; ++tick) {
    // Alternating: every advance is given a state the workspace did not produce last.
    const FrameRecord a = trial::advance(*model_, original, feed.at(*model_, tick), options, workspace);
    const FrameRecord b = trial::advance(*model_, copy, feed.at(*model_, tick), options, workspace);
    expect_same_frame(a, recorded_->frames[tick]);
    expect_same_frame(b, recorded_->frames[tick]);
  }
  EXPECT_TRUE(copy == original);
}

// One model, two trials from different points: each, stepped in turn with its own workspace at 2 threads, gives the
// frames of the solo recording.
TEST_F(TrialLayer, OneModelServesTwoTrialsSteppingIndependently) {
  LoggedFeed feed(recorded_->log);
  TrialState early = model_->initial_state();
  trial::TrialWorkspace early_workspace, late_workspace;
  run(early, 330, early_workspace, feed);
  TrialState late = early;
  run(late, 370, late_workspace, feed);
  for (std::size_t step = 0; step < 40; ++step) {
    const auto a = run(early, early.engine.frame + 1, early_workspace, feed, 2);
    const auto b = run(late, late.engine.frame + 1, late_workspace, feed, 2);
    expect_same_frame(a.at(0), recorded_->frames[330 + step]);
    expect_same_frame(b.at(0), recorded_->frames[370 + step]);
  }
  EXPECT_FALSE(early == late);
}

// Two trials from the initial state on one workspace, stepped in turn: the workspace rebuilds its caches from the
// initial state as a new one starts from it, and both give the recorded frames.
TEST_F(TrialLayer, TwoTrialsFromTheStartShareOneWorkspace) {
  LoggedFeed feed(recorded_->log);
  TrialState a = model_->initial_state(), b = model_->initial_state();
  trial::TrialWorkspace workspace;
  sim::ExecutionOptions options;
  for (std::size_t tick = 0; tick < 30; ++tick) {
    expect_same_frame(trial::advance(*model_, a, feed.at(*model_, tick), options, workspace), recorded_->frames[tick]);
    expect_same_frame(trial::advance(*model_, b, feed.at(*model_, tick), options, workspace), recorded_->frames[tick]);
  }
  EXPECT_EQ(a.rigid->next_haptic_tick, 501u) << "30 frames of 1/60 s at 1 kHz";
}

// A snapshot of the state mid-trial restores every field bit for bit; a state differing in one field is not equal.
TEST_F(TrialLayer, ASnapshotRestoresTheStateFieldByField) {
  LoggedFeed feed(recorded_->log);
  TrialState state = model_->initial_state();
  trial::TrialWorkspace workspace;
  run(state, 380, workspace, feed);
  ASSERT_EQ(state.previous_probes.at(0).at(0), 1.0) << "the blade is in the mouth";
  const TrialState restored = recorder::restore_trial(*model_, recorder::snapshot_trial(*model_, state));
  EXPECT_TRUE(restored == state);
  EXPECT_EQ(sim::state_hash(restored.engine), sim::state_hash(state.engine));
  EXPECT_EQ(restored.controls.controls.jaw_opening_rad, state.controls.controls.jaw_opening_rad);
  EXPECT_EQ(restored.ett_placed, state.ett_placed);
  EXPECT_EQ(restored.previous_probes, state.previous_probes);
  ASSERT_TRUE(restored.rigid && state.rigid);
  EXPECT_TRUE(restored.rigid->proxy_placed);
  EXPECT_EQ(restored.rigid->previous_hip_m, state.rigid->previous_hip_m);
  EXPECT_EQ(restored.rigid->next_haptic_tick, state.rigid->next_haptic_tick);
  EXPECT_EQ(restored.rigid->haptic_snapshot.soft_force_N, state.rigid->haptic_snapshot.soft_force_N);
  EXPECT_EQ(restored.rigid->soft_rest_positions_m, state.rigid->soft_rest_positions_m);
  EXPECT_EQ(restored.rigid->interaction.rigid.proxy_transform, state.rigid->interaction.rigid.proxy_transform);
  EXPECT_EQ(restored.rigid->interaction.rigid.track.step_count, state.rigid->interaction.rigid.track.step_count);
  EXPECT_EQ(restored.rigid->interaction.previous_tip_m, state.rigid->interaction.previous_tip_m);
  EXPECT_EQ(restored.rigid->interaction.soft_mesh_frames_at_refit.size(),
            state.rigid->interaction.soft_mesh_frames_at_refit.size());

  TrialState moved = restored;
  moved.rigid->previous_hip_m.x() += 1e-12;
  EXPECT_FALSE(moved == state);
  moved = restored;
  moved.rigid->interaction.rigid.proxy_linear_velocity_m_per_s[1] += 1e-6f;
  EXPECT_FALSE(moved == state);
  moved = restored;
  moved.engine.velocities_m_per_s[7].z() += 1e-12;
  EXPECT_FALSE(moved == state);
}

// A recording's snapshots: sections unchanged since the last stored one are references to it, restored through the
// earlier snapshots; a changed section is stored again; a reference nothing resolves is refused.
TEST_F(TrialLayer, SnapshotsReferToTheSectionsAnEarlierOneStored) {
  LoggedFeed feed(recorded_->log);
  TrialState state = model_->initial_state();
  trial::TrialWorkspace workspace;
  run(state, 300, workspace, feed);
  recorder::SnapshotEncoder encoder;
  std::map<std::int64_t, std::vector<std::uint8_t>> logged;
  logged[299] = encoder.encode(*model_, state, 299);
  TrialState later = state;
  for (std::size_t tick = 300; tick < 330; ++tick)
    trial::advance(*model_, later, feed.at(*model_, tick), {}, workspace);
  ASSERT_EQ(later.rigid->soft_rest_positions_m, state.rigid->soft_rest_positions_m) << "no adjustment ended";
  logged[329] = encoder.encode(*model_, later, 329);
  const std::vector<std::uint8_t> whole = recorder::snapshot_trial(*model_, later);
  const std::size_t rest_section_bytes = 8 + 24 * later.engine.positions_m.size();
  EXPECT_EQ(logged[299].size(), recorder::snapshot_trial(*model_, state).size());
  EXPECT_LE(logged[329].size() + rest_section_bytes, whole.size());

  const recorder::EarlierSnapshot earlier = [&logged](std::int64_t tick) { return logged.at(tick); };
  EXPECT_TRUE(recorder::restore_trial(*model_, logged[329], earlier) == later);
  EXPECT_TRUE(recorder::restore_trial(*model_, logged[299], earlier) == state);
  EXPECT_TRUE(recorder::restore_trial(*model_, whole) == later);
  EXPECT_THROW(recorder::restore_trial(*model_, logged[329]), Error);
  const recorder::EarlierSnapshot itself = [&logged](std::int64_t) { return logged.at(329); };
  EXPECT_THROW(recorder::restore_trial(*model_, logged[329], itself), Error) << "a reference to a reference";

  TrialState adjusted = later;
  adjusted.rigid->soft_rest_positions_m[11].y() += 1e-9;
  logged[359] = encoder.encode(*model_, adjusted, 359);
  const recorder::TrialStateBytes parts = recorder::unpack_trial_state(logged[359]);
  ASSERT_EQ(parts.sections.size(), 1 + state.rigid->interaction.soft_mesh_frames_at_refit.size());
  EXPECT_FALSE(parts.sections[0].earlier_tick) << "the changed rest positions are stored again";
  for (std::size_t i = 1; i < parts.sections.size(); ++i)
    EXPECT_TRUE(parts.sections[i].earlier_tick) << "the cluster frames of mesh " << i - 1 << " are referred to";
  EXPECT_EQ(recorder::unpack_trial_state(logged[329]).sections[0].earlier_tick, std::optional<std::int64_t>(299));
  EXPECT_TRUE(recorder::restore_trial(*model_, logged[359], earlier) == adjusted);
}

// Snapshot bytes come from files: truncated, flipped or inflated bytes end in an eti::Error (or, where a flip only
// changes a value, in a state), never in a crash or another exception (the sanitizer pass runs this too).
TEST_F(TrialLayer, HostileSnapshotBytesEndInAnError) {
  const TrialState state = model_->initial_state();
  recorder::SnapshotEncoder encoder;
  const std::vector<std::uint8_t> first = encoder.encode(*model_, state, 59);
  const std::vector<std::uint8_t> second = encoder.encode(*model_, state, 119);
  const recorder::EarlierSnapshot earlier = [&](std::int64_t tick) {
    if (tick != 59) throw Error("no such snapshot");
    return first;
  };
  ASSERT_TRUE(recorder::restore_trial(*model_, second, earlier) == state);
  const auto outcome = [&](const std::vector<std::uint8_t>& bytes) {
    try {
      recorder::restore_trial(*model_, bytes, earlier);
      return 0;
    } catch (const Error&) {
      return 1;
    }
  };
  for (const std::vector<std::uint8_t>* bytes : {&first, &second}) {
    int truncations_refused = 0, prefixes = 0;
    for (std::size_t size = 0; size < bytes->size(); size += 1 + size / 7, ++prefixes)
      truncations_refused += outcome(std::vector<std::uint8_t>(bytes->begin(), bytes->begin() + size));
    EXPECT_EQ(truncations_refused, prefixes) << "every truncation is refused";
    std::vector<std::uint8_t> longer = *bytes;
    longer.push_back(0);
    EXPECT_EQ(outcome(longer), 1) << "trailing bytes";
    for (std::size_t at = 0; at < bytes->size(); at += 1 + at / 5) {
      std::vector<std::uint8_t> flipped = *bytes;
      flipped[at] ^= 0xff;
      outcome(flipped);  // an error or a state; anything else fails the test
    }
  }
  for (std::size_t field : {18u, 27u, 35u}) {  // the section count, the first section's size, the next header
    std::vector<std::uint8_t> inflated = second;
    for (std::size_t k = 0; k < 8 && field + k < inflated.size(); ++k) inflated[field + k] = 0x7f;
    EXPECT_EQ(outcome(inflated), 1) << "a count or size beyond the bytes at byte " << field;
  }
}

// The capsule-pusher scene: one model, two trials with different pushes (one a quarter second behind), stepped in
// turn; each matches its own solo run on a model of its own.
TEST(TrialModelSharing, TwoPushesOnOneModelEachEqualTheirSoloRun) {
  const std::string scene = recorder::capsule_pusher_scene_text(5, 3, 2);
  const auto shared = trial::make_capsule_pusher_model(scene);
  auto step = [](const trial::TrialModel& model, TrialState& state, trial::TrialWorkspace& workspace, double lag_s) {
    const double t = static_cast<double>(state.engine.frame + 1) * model.frame_dt_s() - lag_s;
    trial::FrameInputs inputs;
    inputs.laryngoscope = recorder::capsule_pusher_script(t);
    return trial::advance(model, state, inputs, {}, workspace);
  };
  TrialState a = shared->initial_state(), b = shared->initial_state();
  trial::TrialWorkspace workspace;  // one workspace for both: it follows whichever state it is given
  std::vector<std::uint64_t> a_hashes, b_hashes;
  int a_contact_frames = 0;
  for (int frame = 0; frame < 200; ++frame) {
    const FrameRecord record = step(*shared, a, workspace, 0.0);
    a_hashes.push_back(record.state_hash);
    a_contact_frames += record.probes[2][0] == 1.0;
    b_hashes.push_back(step(*shared, b, workspace, 0.25).state_hash);
  }
  EXPECT_GT(a_contact_frames, 30) << "the capsule pushes the block";
  EXPECT_NE(a_hashes.back(), b_hashes.back());
  for (const auto& [lag_s, hashes] : {std::pair{0.0, a_hashes}, std::pair{0.25, b_hashes}}) {
    const auto own = trial::make_capsule_pusher_model(scene);
    TrialState solo = own->initial_state();
    trial::TrialWorkspace solo_workspace;
    for (int frame = 0; frame < 200; ++frame)
      ASSERT_EQ(step(*own, solo, solo_workspace, lag_s).state_hash, hashes[frame])
          << "lag " << lag_s << " frame " << frame;
  }
}
}  // namespace
}  // namespace eti
