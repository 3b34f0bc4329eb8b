#include "terrain/recorder/topic_filter.h"

#include <fnmatch.h>

#include <sstream>
#include <stdexcept>

namespace terrain {
namespace recorder {
namespace {

std::vector<std::string> SplitComma(const std::string& spec) {
  std::vector<std::string> out;
  std::stringstream in(spec);
  std::string item;
  while (std::getline(in, item, ',')) {
    const auto b = item.find_first_not_of(" \t");
    const auto e = item.find_last_not_of(" \t");
    if (b != std::string::npos) out.push_back(item.substr(b, e - b + 1));
  }
  return out;
}

}  // namespace

TopicFilter::TopicFilter(const std::string& spec) : patterns_(SplitComma(spec)) {}

bool TopicFilter::Matches(const std::string& topic) const {
  if (patterns_.empty()) return true;
  for (const auto& p : patterns_) {
    if (p == topic || fnmatch(p.c_str(), topic.c_str(), 0) == 0) return true;
  }
  return false;
}

std::vector<std::string> TopicFilter::Unmatched(const std::vector<std::string>& topics) const {
  std::vector<std::string> out;
  for (const auto& p : patterns_) {
    bool any = false;
    for (const auto& t : topics) any = any || p == t || fnmatch(p.c_str(), t.c_str(), 0) == 0;
    if (!any) out.push_back(p);
  }
  return out;
}

std::vector<std::pair<std::string, std::string>> ParsePairs(const std::string& spec) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& item : SplitComma(spec)) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == item.size()) {
      throw std::invalid_argument("'" + item + "' is not of the form from=to");
    }
    out.emplace_back(item.substr(0, eq), item.substr(eq + 1));
  }
  return out;
}

}  // namespace recorder
}  // namespace terrain
