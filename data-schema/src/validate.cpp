// The trial-log validator. Everything it checks comes from the machine-readable schema; nothing about the
// layout is repeated here.
#include <fmt/format.h>

#include <cmath>
#include <map>
#include <set>

#include "eti/common/error.hpp"
#include "eti/schema/trial_log.hpp"
#include "trial_log_h5.hpp"

namespace eti::schema {
namespace {
using nlohmann::json;
using Severity = ValidationIssue::Severity;

struct DimensionBinding {
  hsize_t length;
  std::string source;  // dataset that first fixed it
};

class Validator {
 public:
  Validator(const json& schema, ValidationReport& report) : schema_(schema), report_(report) {}

  void run(hid_t file) {
    if (!check_root(file)) return;
    // A log without its outcome is a recording that stopped early: a flush cut short may have extended some
    // datasets and not others, so lengths along one dimension may differ by the rows of that flush.
    incomplete_ = !h5::exists(file, "outcome");
    for (const json& group_spec : schema_.at("groups")) check_group_spec(file, group_spec);
    if (auto it = file_dimensions_.find("frames"); it != file_dimensions_.end())
      report_.frame_count = static_cast<long long>(it->second.length);
    std::map<std::string, hsize_t> shortest;
    for (const Extent& extent : extents_) {
      auto [it, inserted] = shortest.emplace(extent.dimension_key, extent.rows);
      if (!inserted) it->second = std::min(it->second, extent.rows);
    }
    for (const Extent& extent : extents_)
      if (extent.rows > shortest.at(extent.dimension_key))
        report_.rows_beyond_complete.emplace_back(extent.path,
                                                  static_cast<long long>(shortest.at(extent.dimension_key)));
  }

 private:
  void error(std::string message) { report_.issues.push_back({Severity::error, std::move(message)}); }
  void warning(std::string message) { report_.issues.push_back({Severity::warning, std::move(message)}); }

  bool check_root(hid_t file) {
    for (const json& spec : schema_.at("root_attributes")) check_attribute(file, "/", spec);
    if (!h5::has_attribute(file, "schema_version")) return false;
    if (h5::attribute_dtype(file, "schema_version") != "string") return false;
    if (!h5::has_attribute(file, "schema_name") || h5::attribute_dtype(file, "schema_name") != "string" ||
        h5::read_string_attribute(file, "schema_name") != schema_.at("schema").get<std::string>())
      return false;
    const std::string text = h5::read_string_attribute(file, "schema_version");
    report_.schema_version = text;
    SchemaVersion version;
    try {
      version = parse_schema_version(text);
    } catch (const Error& e) {
      error(e.what());
      return false;
    }
    const SchemaVersion supported = parse_schema_version(schema_.at("version").get<std::string>());
    if (version.major != supported.major) {
      error(fmt::format("schema_version {} is {} than this tool reads ({}.x){}", text,
                        version.major > supported.major ? "newer" : "older", supported.major,
                        version.major > supported.major ? "; upgrade eti" : ""));
      return false;
    }
    if (version.minor > supported.minor)
      warning(fmt::format("schema_version {} is a newer minor than {}; content added since is not checked", text,
                          schema_.at("version").get<std::string>()));
    return true;
  }

  void check_attribute(hid_t object, const std::string& where, const json& spec) {
    const std::string name = spec.at("name");
    const std::string place = where == "/" ? "root" : where;
    if (!h5::has_attribute(object, name)) {
      if (spec.value("required", false)) error(fmt::format("{}: missing attribute '{}'", place, name));
      return;
    }
    const std::string expected = spec.at("dtype");
    const std::string actual = h5::attribute_dtype(object, name);
    if (actual != expected) {
      error(fmt::format("{}: attribute '{}' has dtype {}, expected {}", place, name, actual, expected));
      return;
    }
    if (expected != "string") {
      check_number_attribute(object, place, name, expected, spec);
      return;
    }
    const std::string value = h5::read_string_attribute(object, name);
    if (spec.contains("equals") && value != spec.at("equals").get<std::string>())
      error(fmt::format("{}: attribute '{}' is '{}', expected '{}'", place, name, value,
                        spec.at("equals").get<std::string>()));
    if (spec.contains("one_of")) {
      bool found = false;
      for (const json& option : spec.at("one_of")) found = found || option.get<std::string>() == value;
      if (!found)
        error(fmt::format("{}: attribute '{}' is '{}', not one of {}", place, name, value, spec.at("one_of").dump()));
    }
  }

  void check_number_attribute(hid_t object, const std::string& place, const std::string& name, const std::string& dtype,
                              const json& spec) {
    if (!spec.contains("range")) return;
    const double value = dtype == "f64" ? h5::read_double_attribute(object, name)
                                        : static_cast<double>(h5::read_int_attribute(object, name));
    const double low = spec.at("range")[0];
    const double high = spec.at("range")[1];
    if (!std::isfinite(value) || value < low || value > high)
      error(fmt::format("{}: attribute '{}' is {}, outside [{}, {}]", place, name, value, low, high));
  }

  // Every slice [offset, offset + size) of a group's slice table lies inside its data (snapshots in the blob),
  // counting only the complete rows of an incomplete log.
  void check_slices(hid_t file, const std::string& group, const json& slices) {
    const std::string offset_path = group + "/" + slices.at("offset").get<std::string>();
    const std::string size_path = group + "/" + slices.at("size").get<std::string>();
    const std::string data_path = group + "/" + slices.at("within").get<std::string>();
    for (const std::string& path : {offset_path, size_path, data_path})
      if (!h5::is_dataset(file, path) || h5::dataset_shape(file, path).size() != 1) return;  // reported already
    if (h5::dataset_dtype(file, offset_path) != "u64" || h5::dataset_dtype(file, size_path) != "u64") return;
    const auto offsets = h5::read_dataset<std::uint64_t>(file, offset_path);
    const auto sizes = h5::read_dataset<std::uint64_t>(file, size_path);
    const std::uint64_t data_length = h5::dataset_shape(file, data_path).at(0);
    const std::size_t rows = std::min(offsets.size(), sizes.size());
    for (std::size_t i = 0; i < rows; ++i) {
      if (offsets[i] > data_length || sizes[i] > data_length - offsets[i]) {
        if (incomplete_ && i + 1 == rows) return;  // the last slice of a killed flush
        error(fmt::format("'{}' row {}: {} bytes at offset {} do not lie inside '{}' ({} bytes)", size_path, i,
                          sizes[i], offsets[i], data_path, data_length));
        return;
      }
    }
  }

  // Expands "a/*/b" patterns into the existing group paths.
  std::vector<std::string> expand(hid_t file, const std::string& pattern) {
    std::vector<std::string> paths = {""};
    size_t start = 0;
    while (start < pattern.size()) {
      size_t end = pattern.find('/', start);
      if (end == std::string::npos) end = pattern.size();
      const std::string part = pattern.substr(start, end - start);
      std::vector<std::string> next;
      for (const std::string& prefix : paths) {
        if (part == "*") {
          const std::string parent = prefix.empty() ? "/" : prefix;
          if (!h5::is_group(file, parent)) continue;
          h5::Handle group = h5::open_group(file, parent);
          for (const std::string& child : h5::list_children(group.get())) {
            const std::string path = prefix.empty() ? child : prefix + "/" + child;
            if (h5::is_group(file, path)) next.push_back(path);
          }
        } else {
          next.push_back(prefix.empty() ? part : prefix + "/" + part);
        }
      }
      paths = std::move(next);
      start = end + 1;
    }
    return paths;
  }

  void check_group_spec(hid_t file, const json& spec) {
    const std::string pattern = spec.at("path");
    const bool wildcard = pattern.find('*') != std::string::npos;
    for (const std::string& path : expand(file, pattern)) {
      if (!h5::exists(file, path)) {
        if (wildcard) continue;
        if (spec.value("required", false)) {
          error(fmt::format("missing group '{}'", path));
        } else if (spec.value("missing", "") == "warning") {
          warning(spec.value("missing_message", fmt::format("optional group '{}' is absent", path)));
        }
        continue;
      }
      if (!h5::is_group(file, path)) {
        error(fmt::format("'{}' should be a group", path));
        continue;
      }
      h5::Handle group = h5::open_group(file, path);
      for (const json& attribute : spec.value("attributes", json::array()))
        check_attribute(group.get(), path, attribute);
      std::map<std::string, DimensionBinding> group_dimensions;
      for (const json& dataset : spec.value("datasets", json::array()))
        check_dataset(file, path + "/" + dataset.at("name").get<std::string>(), dataset, group_dimensions);
      if (spec.contains("slices")) check_slices(file, path, spec.at("slices"));
    }
  }

  bool bind_dimension(const std::string& name, hsize_t length, const std::string& path,
                      std::map<std::string, DimensionBinding>& group_dimensions) {
    const json& dimensions = schema_.at("dimensions");
    if (!dimensions.contains(name)) {
      error(fmt::format("schema error: '{}' uses undeclared dimension '{}'", path, name));
      return false;
    }
    auto& table = dimensions.at(name).value("scope", "file") == "group" ? group_dimensions : file_dimensions_;
    auto [it, inserted] = table.emplace(name, DimensionBinding{length, path});
    if (!inserted && incomplete_ && length != it->second.length) {
      // The shortest length is the count of complete rows. One warning per dimension.
      if (warned_dimensions_.insert(name).second)
        warning(
            fmt::format("'{}' has {} along '{}', '{}' has {} (rows in flight when the recording stopped; "
                        "readers use the shortest)",
                        path, length, name, it->second.source, it->second.length));
      if (length < it->second.length) it->second = DimensionBinding{length, path};
      return true;
    }
    if (!inserted && it->second.length != length) {
      error(fmt::format("'{}' has {} along '{}', but '{}' has {}", path, length, name, it->second.source,
                        it->second.length));
      return false;
    }
    return true;
  }

  void check_dataset(hid_t file, const std::string& path, const json& spec,
                     std::map<std::string, DimensionBinding>& group_dimensions) {
    if (!h5::exists(file, path)) {
      if (spec.value("required", false)) error(fmt::format("missing dataset '{}'", path));
      return;
    }
    if (!h5::is_dataset(file, path)) {
      error(fmt::format("'{}' should be a dataset", path));
      return;
    }
    const std::string expected_dtype = spec.at("dtype");
    const std::string dtype = h5::dataset_dtype(file, path);
    if (dtype != expected_dtype) {
      error(fmt::format("'{}' has dtype {}, expected {}", path, dtype, expected_dtype));
      return;
    }
    const std::vector<hsize_t> shape = h5::dataset_shape(file, path);
    const json& expected_shape = spec.at("shape");
    if (shape.size() != expected_shape.size()) {
      error(fmt::format("'{}' has rank {}, expected shape {}", path, shape.size(), expected_shape.dump()));
      return;
    }
    for (size_t axis = 0; axis < shape.size(); ++axis) {
      const json& dim = expected_shape[axis];
      if (dim.is_number_integer()) {
        if (shape[axis] != dim.get<hsize_t>()) {
          error(fmt::format("'{}' has {} along axis {}, expected {}", path, shape[axis], axis, dim.get<long long>()));
          return;
        }
      } else if (!bind_dimension(dim.get<std::string>(), shape[axis], path, group_dimensions)) {
        return;
      } else if (axis == 0) {
        const std::string name = dim.get<std::string>();
        const bool group_scope = schema_.at("dimensions").at(name).value("scope", "file") == "group";
        extents_.push_back({path, group_scope ? name + "@" + path.substr(0, path.rfind('/')) : name, shape[0]});
      }
    }
    h5::Handle dataset = h5::open_dataset(file, path);
    if (!h5::has_attribute(dataset.get(), "units")) {
      error(fmt::format("'{}' has no 'units' attribute (expected '{}')", path, spec.at("units").get<std::string>()));
    } else if (h5::attribute_dtype(dataset.get(), "units") != "string") {
      error(fmt::format("'{}': 'units' attribute is not text", path));
    } else {
      const std::string units = h5::read_string_attribute(dataset.get(), "units");
      if (units != spec.at("units").get<std::string>())
        error(fmt::format("'{}' has units '{}', expected '{}'", path, units, spec.at("units").get<std::string>()));
    }
    if (dtype == "string") {
      h5::read_string_list(file, path);  // readable at all (throws on a truncated file)
      return;
    }
    check_values(file, path, spec, dtype, shape);
  }

  void check_values(hid_t file, const std::string& path, const json& spec, const std::string& dtype,
                    const std::vector<hsize_t>& shape) {
    const bool wants_values =
        spec.contains("monotonic") || spec.value("finite", false) || spec.contains("enum") || spec.contains("range");
    if (!wants_values) return;
    // Integers up to 2^53 are exact in double, far beyond any tick or event code a trial produces.
    const std::vector<double> values = h5::read_dataset<double>(file, path);
    size_t row_size = 1;
    for (size_t axis = 1; axis < shape.size(); ++axis) row_size *= shape[axis];
    const bool floating = dtype == "f64" || dtype == "f32";
    if (floating && spec.value("finite", false)) {
      for (size_t i = 0; i < values.size(); ++i) {
        if (!std::isfinite(values[i])) {
          error(fmt::format("'{}' row {} holds a non-finite value ({})", path, i / row_size, values[i]));
          return;
        }
      }
    }
    if (spec.contains("monotonic") && shape.size() == 1) {
      const bool strict = spec.at("monotonic") == "increasing";
      for (size_t i = 1; i < values.size(); ++i) {
        if (values[i] < values[i - 1] || (strict && values[i] == values[i - 1])) {
          error(fmt::format("'{}' is not {} at row {} ({} after {})", path,
                            strict ? "strictly increasing" : "non-decreasing", i, values[i], values[i - 1]));
          return;
        }
      }
    }
    if (spec.contains("enum")) {
      const json& table = schema_.at("enums").at(spec.at("enum").get<std::string>());
      for (size_t i = 0; i < values.size(); ++i) {
        if (!table.contains(fmt::format("{}", static_cast<long long>(values[i])))) {
          error(fmt::format("'{}' row {} holds {}, not a known {}", path, i, values[i],
                            spec.at("enum").get<std::string>()));
          return;
        }
      }
    }
    if (spec.contains("range")) {
      const double low = spec.at("range")[0];
      const double high = spec.at("range")[1];
      for (size_t i = 0; i < values.size(); ++i) {
        if (values[i] < low || values[i] > high) {
          error(fmt::format("'{}' row {} holds {}, outside [{}, {}]", path, i / row_size, values[i], low, high));
          return;
        }
      }
    }
  }

  const json& schema_;
  ValidationReport& report_;
  std::map<std::string, DimensionBinding> file_dimensions_;
  struct Extent {
    std::string path;
    std::string dimension_key;  // "frames", or "samples@inputs/scope" for a group-scoped dimension
    hsize_t rows;
  };
  std::vector<Extent> extents_;
  bool incomplete_ = false;
  std::set<std::string> warned_dimensions_;
};
}  // namespace

ValidationReport validate_trial_log(const std::filesystem::path& path) {
  ValidationReport report;
  try {
    h5::Handle file = h5::open_file_read(path);
    Validator validator(trial_log_schema(), report);
    validator.run(file.get());
  } catch (const Error& e) {
    // A read that fails part-way (a truncated or corrupt file) ends the check with the reason.
    report.issues.push_back({Severity::error, e.what()});
  }
  return report;
}
}  // namespace eti::schema
