// Strict parsing of command-line values (docs/cli.md): comma-separated
// vectors without spaces, finite numbers only, the exact count. Errors are
// UsageError with one line naming the option and the offending text.
#pragma once

#include <stdexcept>
#include <string>
#include <utility>

#include <Eigen/Core>

namespace ppcm::cli {

struct UsageError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

double parse_number(const std::string& option, const std::string& text);
Eigen::VectorXd parse_vector(const std::string& option, const std::string& text, int count);
int parse_int(const std::string& option, const std::string& text, int min, int max);
// --shard i/N: (i, N) with 0 <= i < N.
std::pair<int, int> parse_shard(const std::string& text);

}  // namespace ppcm::cli
