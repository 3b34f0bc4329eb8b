#pragma once
// Topic selection of record / replay: comma-separated names or glob patterns.
#include <string>
#include <vector>

namespace terrain {
namespace recorder {

class TopicFilter {
 public:
  // "" selects everything; "terrain/frames,terrain/grid_*" selects those (fnmatch globs).
  explicit TopicFilter(const std::string& spec = "");
  bool all() const { return patterns_.empty(); }
  bool Matches(const std::string& topic) const;
  // Patterns that match none of `topics` (to report typos).
  std::vector<std::string> Unmatched(const std::vector<std::string>& topics) const;
  const std::vector<std::string>& patterns() const { return patterns_; }

 private:
  std::vector<std::string> patterns_;
};

// "a=b,c=d" -> {{"a","b"},{"c","d"}}; throws std::invalid_argument on an entry without '='.
std::vector<std::pair<std::string, std::string>> ParsePairs(const std::string& spec);

}  // namespace recorder
}  // namespace terrain
