#include "arguments.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <vector>

namespace ppcm::cli {

double parse_number(const std::string& option, const std::string& text) {
  const char* s = text.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s, &end);
  if (text.empty() || end != s + text.size() || std::isspace(static_cast<unsigned char>(text[0])))
    throw UsageError(option + ": '" + text + "' is not a number");
  if (!std::isfinite(v) || errno == ERANGE)
    throw UsageError(option + ": '" + text + "' is not a finite number");
  return v;
}

Eigen::VectorXd parse_vector(const std::string& option, const std::string& text, int count) {
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    const size_t comma = text.find(',', start);
    parts.push_back(text.substr(start, comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (static_cast<int>(parts.size()) != count)
    throw UsageError(option + " takes " + std::to_string(count) + " comma-separated values (got " +
                     std::to_string(parts.size()) + " in '" + text + "')");
  Eigen::VectorXd v(count);
  for (int i = 0; i < count; ++i) v(i) = parse_number(option, parts[i]);
  return v;
}

int parse_int(const std::string& option, const std::string& text, int min, int max) {
  const char* s = text.c_str();
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(s, &end, 10);
  if (text.empty() || end != s + text.size() || errno == ERANGE || v < min || v > max)
    throw UsageError(option + " takes a whole number from " + std::to_string(min) + " to " + std::to_string(max) +
                     " (got '" + text + "')");
  return static_cast<int>(v);
}

std::pair<int, int> parse_shard(const std::string& text) {
  const size_t slash = text.find('/');
  const std::string bad = "--shard takes i/N with 0 <= i < N (got '" + text + "')";
  if (slash == std::string::npos) throw UsageError(bad);
  int i, n;
  try {
    n = parse_int("--shard", text.substr(slash + 1), 1, 1000000);
    i = parse_int("--shard", text.substr(0, slash), 0, n - 1);
  } catch (const UsageError&) {
    throw UsageError(bad);
  }
  return {i, n};
}

}  // namespace ppcm::cli
