// `ppcm batch forward|inverse|modes`: many questions through one process.
// JSON Lines in (stdin or --input FILE; one object per line, the command's
// flags without the dashes) and out (per line the object `ppcm <command>
// --json` prints, with "line", and "warm" for forward and inverse), or CSV
// with --csv. Lines are solved in order, each from the previous answer when
// the two are close (README "Batches"), on --jobs threads (contiguous
// blocks), --shard i/N of them. Exit status: 0 every line answered, 1 some
// line not (a bad line among them), 2 bad batch options or input file.
#pragma once

#include <memory>
#include <optional>
#include <ostream>
#include <string>

#include "commands.hpp"

namespace CLI {
class App;
}

namespace ppcm::cli {

struct BatchArgs {
  std::string command;  // forward, inverse or modes
  std::string input = "-";
  std::optional<std::string> solver;  // default: the command's own
  std::optional<std::string> time_limit;
  std::optional<std::string> jobs;
  std::optional<std::string> shard;
  std::string warm = "verified";
  bool csv = false;
};

struct BatchCommand {
  CLI::App* cmd = nullptr;
  std::shared_ptr<BatchArgs> args;
};

// Registers `batch` on app; the model options (--model, --segments,
// --axial-compliance) go to `common`, as every command's do.
BatchCommand add_batch_command(CLI::App& app, CommonOptions& common);
// Throws UsageError (exit 2) for bad batch options or an unreadable input,
// before anything is written; a bad line is an answer (status bad_input).
int run_batch(const Model& model, const CommonOptions& common, const BatchCommand& batch, std::ostream& out);

}  // namespace ppcm::cli
