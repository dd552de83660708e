#include "fuzz_support.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <fstream>
#include <stdexcept>

namespace eti::fuzz {
namespace {
// A file rewritten at every run: in memory (/dev/shm) where there is one, since a disk's journal makes the write cost
// more than the reader.
std::filesystem::path scratch_directory() {
  std::error_code error;
  if (std::filesystem::is_directory("/dev/shm", error)) return "/dev/shm";
  return std::filesystem::temp_directory_path();
}
}  // namespace

ScratchFile::ScratchFile(std::string_view name)
    : path_(scratch_directory() / fmt::format("eti-fuzz-{}-{}", ::getpid(), name)) {}

ScratchFile::~ScratchFile() {
  std::error_code ignored;
  std::filesystem::remove(path_, ignored);
}

const std::filesystem::path& ScratchFile::write(std::string_view bytes) {
  std::ofstream out(path_, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out.flush()) throw std::runtime_error("fuzz: cannot write the scratch file " + path_.string());
  return path_;
}

std::string_view sample_features_csv() {
  return "trial_id,subject_id,features_version,gum_force_max_N,gum_force_mean_N,depth_max_cm,depth_mean_cm,"
         "pitch_peaks,yaw_peaks,pitch_rocking_deg,yaw_rocking_deg,attempts,trial_time_s,glottic_open_max_pct,"
         "glottic_open_mean_pct,ett_velocity_max_cm_per_s,ett_velocity_mean_cm_per_s,head_angle_deg,ett_attempts,"
         "blade_slips\n"
         "t1,s1,1.0,4.1,2.0,5.5,3.1,2,1,6.5,3.2,1,31.5,72,40,9.5,3.1,12,1,0\n"
         "t2,s1,1.0,9.8,4.4,6.1,3.9,5,3,11.0,7.5,2,48.0,55,30,14.0,5.2,8,2,1\n"
         "t3,s2,1.0,2.2,1.1,5.0,2.8,1,0,3.1,1.9,1,22.0,85,52,7.0,2.5,15,1,0\n"
         "t4,s2,1.0,12.5,6.0,6.8,4.2,7,4,14.5,9.0,3,61.0,38,21,18.0,6.3,5,3,2\n";
}
}  // namespace eti::fuzz
