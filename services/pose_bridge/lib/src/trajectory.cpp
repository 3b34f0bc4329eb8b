#include "terrain/pose_bridge/trajectory.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>
#include <utility>

namespace terrain {
namespace pose_bridge {
namespace {

constexpr int64_t kNsPerSecond = 1000000000;
constexpr const char* kFieldNames[8] = {"timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw"};

std::vector<std::string> Tokenize(const std::string& line) {
  std::vector<std::string> tokens;
  std::string current;
  for (char c : line) {
    if (std::isspace(static_cast<unsigned char>(c)) || c == ',') {
      if (!current.empty()) tokens.push_back(std::move(current));
      current.clear();
    } else {
      current.push_back(c);
    }
  }
  if (!current.empty()) tokens.push_back(std::move(current));
  return tokens;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool LooksNonFinite(const std::string& token) {
  const std::string lower = Lower(token);
  return lower.find("nan") != std::string::npos || lower.find("inf") != std::string::npos;
}

bool ParseDouble(const std::string& token, double* value) {
  errno = 0;
  char* end = nullptr;
  *value = std::strtod(token.c_str(), &end);
  return end != token.c_str() && *end == '\0' && errno != ERANGE;
}

}  // namespace

Eigen::Isometry3d PoseSample::CameraToWorld() const {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = orientation.toRotationMatrix();
  t.translation() = position;
  return t;
}

bool ParseTimestampNs(const std::string& token, int64_t* stamp_ns, std::string* why) {
  auto fail = [&](const std::string& reason) {
    if (why != nullptr) *why = "timestamp '" + token + "' " + reason;
    return false;
  };
  if (token.empty()) return fail("is empty");
  if (LooksNonFinite(token)) return fail("is not a finite number");
  if (token[0] == '-') return fail("is negative");
  const bool exponent = token.find_first_of("eE") != std::string::npos;
  if (exponent) {
    errno = 0;
    char* end = nullptr;
    const long double seconds = std::strtold(token.c_str(), &end);
    if (end == token.c_str() || *end != '\0' || errno == ERANGE) return fail("is not a number");
    if (!(seconds >= 0)) return fail("is negative");
    if (seconds > 9.2e9L) return fail("is out of range (more than 9.2e9 s)");
    *stamp_ns = static_cast<int64_t>(std::llround(seconds * 1e9L));
    return true;
  }
  size_t i = (token[0] == '+') ? 1 : 0;
  int64_t seconds = 0;
  size_t int_digits = 0;
  for (; i < token.size() && std::isdigit(static_cast<unsigned char>(token[i])); ++i) {
    if (++int_digits > 10) return fail("is out of range (more than 10 integer digits)");
    seconds = seconds * 10 + (token[i] - '0');
  }
  int64_t fraction_ns = 0;
  size_t frac_digits = 0;
  bool round_up = false;
  if (i < token.size() && token[i] == '.') {
    ++i;
    for (; i < token.size() && std::isdigit(static_cast<unsigned char>(token[i])); ++i) {
      ++frac_digits;
      if (frac_digits <= 9) {
        fraction_ns = fraction_ns * 10 + (token[i] - '0');
      } else if (frac_digits == 10) {
        round_up = token[i] >= '5';
      }
    }
  }
  if (i != token.size()) return fail("is not a decimal number of seconds");
  if (int_digits == 0 && frac_digits == 0) return fail("has no digits");
  for (size_t k = frac_digits; k < 9; ++k) fraction_ns *= 10;
  if (seconds > 9200000000LL) return fail("is out of range (more than 9.2e9 s)");
  *stamp_ns = seconds * kNsPerSecond + fraction_ns + (round_up ? 1 : 0);
  return true;
}

std::string FormatStamp(int64_t stamp_ns) {
  std::ostringstream out;
  const bool negative = stamp_ns < 0;
  const uint64_t magnitude =
      negative ? static_cast<uint64_t>(-(stamp_ns + 1)) + 1 : static_cast<uint64_t>(stamp_ns);
  out << (negative ? "-" : "") << magnitude / kNsPerSecond << "." << std::setw(9)
      << std::setfill('0') << magnitude % kNsPerSecond;
  return out.str();
}

ParsedLine ParseLine(const std::string& line, const TrajectoryParseOptions& options) {
  ParsedLine result;
  const size_t first = line.find_first_not_of(" \t\r\n");
  if (first == std::string::npos || line[first] == '#') return result;  // kIgnored
  auto error = [&](const std::string& why) {
    result.kind = LineKind::kError;
    result.error = why;
    return result;
  };
  const std::vector<std::string> tokens = Tokenize(line);
  if (tokens.empty()) return result;  // only separators
  if (Lower(tokens[0]) == "lost") {
    if (tokens.size() != 2) {
      return error("expected 'LOST <timestamp>', got " + std::to_string(tokens.size()) + " fields");
    }
    std::string why;
    if (!ParseTimestampNs(tokens[1], &result.stamp_ns, &why)) return error(why);
    result.kind = LineKind::kLost;
    return result;
  }
  if (tokens.size() != 8) {
    return error("expected 8 fields (timestamp tx ty tz qx qy qz qw), got " +
                 std::to_string(tokens.size()));
  }
  std::string why;
  if (!ParseTimestampNs(tokens[0], &result.stamp_ns, &why)) return error(why);
  double v[7];
  for (int k = 0; k < 7; ++k) {
    const std::string& token = tokens[k + 1];
    if (!ParseDouble(token, &v[k])) {
      return error("field '" + std::string(kFieldNames[k + 1]) + "' = '" + token +
                   "' is not a number");
    }
    if (!std::isfinite(v[k])) {
      return error("field '" + std::string(kFieldNames[k + 1]) + "' is " +
                   (std::isnan(v[k]) ? "NaN" : "infinite"));
    }
  }
  Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);  // w, x, y, z
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > options.quaternion_tolerance()) {
    std::ostringstream msg;
    msg << "quaternion (qx qy qz qw) has norm " << std::setprecision(9) << norm
        << ", not within " << options.quaternion_tolerance() << " of 1";
    return error(msg.str());
  }
  q.coeffs() /= norm;
  result.kind = LineKind::kPose;
  result.pose.stamp_ns = result.stamp_ns;
  result.pose.position = Eigen::Vector3d(v[0], v[1], v[2]);
  result.pose.orientation = q;
  return result;
}

Trajectory ParseTrajectory(std::istream& in, const std::string& source_name,
                           const TrajectoryParseOptions& options) {
  Trajectory trajectory;
  std::string line;
  size_t line_number = 0;
  size_t previous_line = 0;
  while (std::getline(in, line)) {
    ++line_number;
    const std::string where = source_name + ":" + std::to_string(line_number) + ": ";
    ParsedLine parsed = ParseLine(line, options);
    switch (parsed.kind) {
      case LineKind::kIgnored:
        continue;
      case LineKind::kError:
        throw TrajectoryError(where + parsed.error);
      case LineKind::kLost:
        throw TrajectoryError(where +
                              "'LOST' lines belong to the live stream, not to a trajectory file");
      case LineKind::kPose:
        break;
    }
    if (!trajectory.empty()) {
      const int64_t previous = trajectory.back().stamp_ns;
      if (parsed.stamp_ns == previous) {
        throw TrajectoryError(where + "duplicated timestamp " + FormatStamp(parsed.stamp_ns) +
                              " s (also on line " + std::to_string(previous_line) + ")");
      }
      if (parsed.stamp_ns < previous) {
        throw TrajectoryError(where + "timestamp " + FormatStamp(parsed.stamp_ns) +
                              " s goes backwards (line " + std::to_string(previous_line) +
                              " has " + FormatStamp(previous) + " s)");
      }
    }
    trajectory.push_back(parsed.pose);
    previous_line = line_number;
  }
  if (in.bad()) throw TrajectoryError(source_name + ": read error");
  if (trajectory.empty()) {
    throw TrajectoryError(source_name + ": no poses (the file is empty or has only comments)");
  }
  return trajectory;
}

Trajectory ReadTrajectoryFile(const std::string& path, const TrajectoryParseOptions& options) {
  std::ifstream in(path);
  if (!in) throw TrajectoryError(path + ": cannot open the trajectory file");
  return ParseTrajectory(in, path, options);
}

void WriteTrajectory(std::ostream& out, const Trajectory& trajectory) {
  std::ostringstream line;
  for (const auto& s : trajectory) {
    line.str("");
    line << FormatStamp(s.stamp_ns) << std::setprecision(17);
    line << " " << s.position.x() << " " << s.position.y() << " " << s.position.z();
    line << " " << s.orientation.x() << " " << s.orientation.y() << " " << s.orientation.z()
         << " " << s.orientation.w();
    out << line.str() << "\n";
  }
}

LineStreamParser::LineStreamParser(std::string source_name, const TrajectoryParseOptions& options)
    : source_(std::move(source_name)), options_(options) {}

LineStreamParser::Event LineStreamParser::Feed(const std::string& line) {
  ++lines_;
  Event event;
  ParsedLine parsed = ParseLine(line, options_);
  auto reject = [&](const std::string& why) {
    ++rejected_;
    event = Event();
    event.kind = LineKind::kError;
    event.error = source_ + ":" + std::to_string(lines_) + ": " + why;
    last_error_ = event.error;
    return event;
  };
  switch (parsed.kind) {
    case LineKind::kIgnored:
      return event;
    case LineKind::kError:
      return reject(parsed.error);
    case LineKind::kPose:
      if (have_pose_ && parsed.stamp_ns <= last_pose_ns_) {
        return reject("pose timestamp " + FormatStamp(parsed.stamp_ns) +
                      " s is not after the previous pose's " + FormatStamp(last_pose_ns_) + " s");
      }
      if (have_lost_ && parsed.stamp_ns <= last_lost_ns_) {
        return reject("pose timestamp " + FormatStamp(parsed.stamp_ns) +
                      " s is not after the LOST report at " + FormatStamp(last_lost_ns_) + " s");
      }
      have_pose_ = true;
      last_pose_ns_ = parsed.stamp_ns;
      ++poses_;
      event.kind = LineKind::kPose;
      event.pose = parsed.pose;
      event.stamp_ns = parsed.stamp_ns;
      return event;
    case LineKind::kLost:
      if (have_pose_ && parsed.stamp_ns <= last_pose_ns_) {
        return reject("LOST timestamp " + FormatStamp(parsed.stamp_ns) +
                      " s is not after the previous pose's " + FormatStamp(last_pose_ns_) + " s");
      }
      if (have_lost_ && parsed.stamp_ns < last_lost_ns_) {
        return reject("LOST timestamp " + FormatStamp(parsed.stamp_ns) +
                      " s is before the previous LOST report at " + FormatStamp(last_lost_ns_) +
                      " s");
      }
      have_lost_ = true;
      last_lost_ns_ = parsed.stamp_ns;
      ++losses_;
      event.kind = LineKind::kLost;
      event.stamp_ns = parsed.stamp_ns;
      return event;
  }
  return event;
}

}  // namespace pose_bridge
}  // namespace terrain
