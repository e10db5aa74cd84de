// Measured records: one CSV file per test run (a stepped-sine point, a
// trajectory). Columns by name: `t` [s], `z` [m], and the excitation: `a_base`
// [m/s^2] or `y` [m] (base-driven; a_base preferred when both) or `force` [N]
// (force-driven). Optional `z_ref` [m] (closed-loop drives). Extra columns are
// ignored. '# key: value' metadata: sample_rate_hz, mass_kg,
// nominal_frequency_hz, nominal_amplitude_m (stepped sines; nothing requires
// them), controller_kp, controller_kv, controller_gain (closed-loop drives;
// without them the controller is fitted to the force, see make_dataset),
// filter (a filter the record passed through before it reached us:
// `lowpass 2000 Hz`, `highpass 5 Hz`, `bandpass 5-2000 Hz` or `none`; the noise
// floor is then read inside its pass band, see preprocess.hpp).
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "../excitation.hpp"
#include "../table.hpp"

namespace nlh {

enum class Drive { base_acceleration, force };

/// A pass band [low_hz, high_hz] a record's channels went through before they reached us
/// (low_hz 0: no high-pass edge; high_hz 0: no low-pass edge).
struct FilterBand {
  double low_hz = 0, high_hz = 0;
  bool any() const { return low_hz > 0 || high_hz > 0; }
  bool low_passed() const { return high_hz > 0; }
  bool high_passed() const { return low_hz > 0; }
  /// "low-passed", "high-passed" or "band-passed"
  std::string kind() const { return low_passed() && high_passed() ? "band-passed" : low_passed() ? "low-passed" : "high-passed"; }
  /// As the 'filter' metadata states it: "bandpass 5-2000 Hz", "lowpass 2000 Hz", "highpass 5 Hz", "none".
  std::string text() const {
    char buf[80];
    if (low_passed() && high_passed()) std::snprintf(buf, sizeof buf, "bandpass %g-%g Hz", low_hz, high_hz);
    else if (any()) std::snprintf(buf, sizeof buf, "%s %g Hz", low_passed() ? "lowpass" : "highpass", low_passed() ? high_hz : low_hz);
    else std::snprintf(buf, sizeof buf, "none");
    return buf;
  }
};

struct Record {
  std::string name, path;              // name = file stem
  std::vector<double> t, z;            // s, m
  Drive drive = Drive::base_acceleration;
  std::vector<double> excitation;      // base acceleration [m/s^2] or force [N]
  std::vector<double> y;               // base displacement if given, else empty
  std::vector<double> z_ref;           // reference position (closed-loop drives), else empty
  std::map<std::string, std::string> metadata;
  double sample_rate_hz = 0.0;
  double mass_kg = std::numeric_limits<double>::quiet_NaN();
  double nominal_frequency_hz = std::numeric_limits<double>::quiet_NaN();
  double nominal_amplitude_m = std::numeric_limits<double>::quiet_NaN();
  FilterBand filter;                   // stated in the metadata ('filter'); none when not stated
  bool filter_stated = false;          // a 'filter' line was given ('none' included)
  std::size_t size() const { return t.size(); }
};

/// Relative spread of the sampling interval tolerated before a record is called irregular.
constexpr double sampling_tolerance = 0.1;

namespace detail {
/// A number followed by an optional "Hz" (as in "2000 Hz" or "5-2000 Hz"), from text[pos]; pos moves past it.
inline bool read_hz(const std::string& text, std::size_t& pos, double& hz) {
  const char* begin = text.c_str() + pos;
  char* end = nullptr;
  hz = std::strtod(begin, &end);
  if (end == begin || !std::isfinite(hz)) return false;
  pos += std::size_t(end - begin);
  while (pos < text.size() && text[pos] == ' ') ++pos;
  if (text.compare(pos, 2, "Hz") == 0 || text.compare(pos, 2, "hz") == 0) pos += 2;
  while (pos < text.size() && text[pos] == ' ') ++pos;
  return true;
}

inline std::string hz_text(double hz) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", hz);
  return buf;
}

/// The 'filter' metadata: "none", "lowpass F [Hz]", "highpass F [Hz]" or "bandpass F1-F2 [Hz]",
/// every edge inside (0, fs/2).
inline FilterBand parse_filter(const std::string& value, double fs, const std::string& file, std::size_t line) {
  const auto fail = [&](const std::string& why) {
    return input_error(file, line, 0, "metadata filter '" + value + "': " + why +
                                          " (expected 'lowpass F Hz', 'highpass F Hz', 'bandpass F1-F2 Hz' or 'none')");
  };
  FilterBand f;
  if (value == "none") return f;
  const std::size_t space = value.find(' ');
  const std::string kind = value.substr(0, space);
  std::size_t pos = space == std::string::npos ? value.size() : space + 1;
  double first = 0, second = 0;
  if (kind != "lowpass" && kind != "highpass" && kind != "bandpass") throw fail("unknown filter kind '" + kind + "'");
  if (!read_hz(value, pos, first)) throw fail("no frequency");
  if (kind == "bandpass") {
    if (pos >= value.size() || value[pos] != '-') throw fail("a band-pass needs two edges 'F1-F2'");
    ++pos;
    while (pos < value.size() && value[pos] == ' ') ++pos;
    if (!read_hz(value, pos, second)) throw fail("no upper edge");
  }
  if (pos != value.size()) throw fail("unexpected '" + value.substr(pos) + "'");
  f.low_hz = kind == "lowpass" ? 0.0 : first;
  f.high_hz = kind == "lowpass" ? first : kind == "bandpass" ? second : 0.0;
  for (double edge : kind == "bandpass" ? std::vector<double>{first, second} : std::vector<double>{first})
    if (!(edge > 0 && edge < 0.5 * fs))
      throw fail("edge " + hz_text(edge) + " Hz is not inside (0, " + hz_text(0.5 * fs) + ") Hz, the sampled band");
  if (kind == "bandpass" && !(second > first)) throw fail("the upper edge must lie above the lower one");
  return f;
}
}  // namespace detail

inline Record record_from_table(const Table& table) {
  Record r;
  r.path = table.file;
  r.name = std::filesystem::path(table.file).stem().string();
  r.metadata = table.metadata;
  for (const char* required : {"t", "z"})
    if (!table.has(required))
      throw input_error(table.file, 0, 0, std::string("missing required column '") + required + "'");
  for (const auto& [column, unit] : {std::pair<const char*, const char*>{"t", "s"}, {"z", "m"}, {"y", "m"},
                                     {"z_ref", "m"}, {"a_base", "m/s^2"}, {"force", "N"}})
    table.require_unit(column, unit);
  r.t = table.column("t");
  r.z = table.column("z");
  const std::size_t n = r.t.size();
  if (n < 3)
    throw input_error(table.file, table.lines.back(), 0,
                      "only " + std::to_string(n) + " sample(s); a record needs at least 3");
  const std::size_t t_col = std::size_t(table.index("t")) + 1;
  std::vector<double> dt(n - 1);
  for (std::size_t i = 1; i < n; ++i) {
    dt[i - 1] = r.t[i] - r.t[i - 1];
    if (!(dt[i - 1] > 0))
      throw input_error(table.file, table.lines[i], t_col, "time does not increase (t = " + std::to_string(r.t[i]) +
                                                               " after " + std::to_string(r.t[i - 1]) + ")");
  }
  std::vector<double> sorted = dt;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  for (std::size_t i = 0; i < dt.size(); ++i)
    if (std::abs(dt[i] - median) > sampling_tolerance * median)
      throw input_error(table.file, table.lines[i + 1], t_col,
                        "irregular sampling: step " + std::to_string(dt[i]) + " s against a typical " +
                            std::to_string(median) + " s (resample to a uniform grid first)");
  const double measured_rate = double(n - 1) / (r.t.back() - r.t.front());
  if (!std::isfinite(measured_rate))  // steps so small (denormal) that the rate overflows
    throw input_error(table.file, table.lines[1], t_col,
                      "time step " + std::to_string(dt[0]) + " s is too small for a sampling rate (is t in seconds?)");
  r.sample_rate_hz = table.metadata_number("sample_rate_hz", measured_rate);
  if (!(r.sample_rate_hz > 0) || std::abs(r.sample_rate_hz - measured_rate) > 0.02 * measured_rate)
    throw input_error(table.file, 0, 0,
                      "metadata sample_rate_hz = " + std::to_string(r.sample_rate_hz) +
                          " disagrees with the time column (" + std::to_string(measured_rate) + " Hz)");
  r.mass_kg = table.metadata_number("mass_kg", r.mass_kg);
  if (std::isfinite(r.mass_kg) && !(r.mass_kg > 0))
    throw input_error(table.file, 0, 0, "metadata mass_kg must be > 0");
  r.nominal_frequency_hz = table.metadata_number("nominal_frequency_hz", r.nominal_frequency_hz);
  r.nominal_amplitude_m = table.metadata_number("nominal_amplitude_m", r.nominal_amplitude_m);
  if (const auto it = table.metadata.find("filter"); it != table.metadata.end()) {
    const auto line = table.metadata_lines.find("filter");
    r.filter = detail::parse_filter(it->second, r.sample_rate_hz, table.file,
                                    line == table.metadata_lines.end() ? 0 : line->second);
    r.filter_stated = true;
  }
  if (table.has("y")) r.y = table.column("y");
  if (table.has("a_base")) {
    r.drive = Drive::base_acceleration;
    r.excitation = table.column("a_base");
  } else if (table.has("y")) {
    r.drive = Drive::base_acceleration;
    r.excitation = second_derivative(r.t, r.y);
    const std::size_t y_col = std::size_t(table.index("y")) + 1;
    for (std::size_t i = 0; i < n; ++i)  // huge y over tiny steps overflows the second difference
      if (!std::isfinite(r.excitation[i]))
        throw input_error(table.file, table.lines[i], y_col,
                          "the base acceleration from 'y' overflows here; check the units of t and y");
  } else if (table.has("force")) {
    r.drive = Drive::force;
    r.excitation = table.column("force");
  } else {
    throw input_error(table.file, 0, 0, "no excitation column (expected 'a_base', 'y' or 'force')");
  }
  if (table.has("z_ref")) r.z_ref = table.column("z_ref");
  return r;
}

inline Record read_record(const std::string& path) { return record_from_table(read_table(path)); }

/// Files and/or folders (every *.csv inside, sorted by name). All records must
/// come from one rig: same drive kind and sampling rate.
inline std::vector<Record> read_records(const std::vector<std::string>& paths) {
  std::vector<std::string> files;
  for (const std::string& p : paths) {
    std::error_code ec;
    if (std::filesystem::is_directory(p, ec)) {
      std::vector<std::string> inside;
      for (const auto& entry : std::filesystem::directory_iterator(p))
        if (entry.is_regular_file() && entry.path().extension() == ".csv") inside.push_back(entry.path().string());
      if (inside.empty()) throw input_error(p, 0, 0, "folder holds no records (*.csv)");
      std::sort(inside.begin(), inside.end());
      files.insert(files.end(), inside.begin(), inside.end());
    } else if (std::filesystem::exists(p, ec)) {
      files.push_back(p);
    } else {
      throw input_error(p, 0, 0, "no such file or folder");
    }
  }
  if (files.empty()) throw InputError("no records given");
  std::vector<Record> records;
  for (const std::string& f : files) {
    records.push_back(read_record(f));
    const Record& first = records.front();
    const Record& r = records.back();
    if (r.drive != first.drive)
      throw input_error(f, 0, 0, "is " + std::string(r.drive == Drive::force ? "force" : "base") +
                                     "-driven but " + first.path + " is not; a data set comes from one rig");
    if (std::abs(r.sample_rate_hz - first.sample_rate_hz) > 1e-3 * first.sample_rate_hz)
      throw input_error(f, 0, 0, "sampled at " + std::to_string(r.sample_rate_hz) + " Hz but " + first.path +
                                     " at " + std::to_string(first.sample_rate_hz) + " Hz");
  }
  return records;
}

/// Writes a record in the format read_record reads.
inline void write_record(std::ostream& out, const Record& r) {
  for (const auto& [key, value] : r.metadata) out << "# " << key << ": " << value << "\n";
  const bool base = r.drive == Drive::base_acceleration;
  const bool with_y = base && r.y.size() == r.t.size();
  const bool with_ref = r.z_ref.size() == r.t.size();
  // SI units in the header, as read_record reads them (and converts from prefixed units)
  out << "t [s],z [m]," << (base ? "a_base [m/s^2]" : "force [N]") << (with_y ? ",y [m]" : "")
      << (with_ref ? ",z_ref [m]" : "") << "\n";
  char buf[160];
  for (std::size_t i = 0; i < r.t.size(); ++i) {
    int len = std::snprintf(buf, sizeof buf, "%.9g,%.9g,%.9g", r.t[i], r.z[i], r.excitation[i]);
    if (with_y) len += std::snprintf(buf + len, sizeof buf - std::size_t(len), ",%.9g", r.y[i]);
    if (with_ref) std::snprintf(buf + len, sizeof buf - std::size_t(len), ",%.9g", r.z_ref[i]);
    out << buf << "\n";
  }
}

}  // namespace nlh
