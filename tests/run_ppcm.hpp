// Running the `ppcm` binary (PPCM_BINARY) as a user runs it, for the tests
// of the tool: exit code, stdout and stderr. ctest runs tests in parallel
// processes, so every temporary file name carries the process id and the
// caller's prefix.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

namespace ppcm_test {

struct Outcome {
  int code = -1;
  std::string out, err;
};

inline std::string temp_path(const std::string& prefix, const std::string& name) {
  return (testing::TempDir().empty() ? std::string("/tmp/") : testing::TempDir()) + prefix +
         std::to_string(getpid()) + "_" + name;
}

inline std::string write_file(const std::string& prefix, const std::string& name, const std::string& text) {
  const std::string path = temp_path(prefix, name);
  std::ofstream(path) << text;
  return path;
}

// `ppcm ARGS` (a shell command line), with stdin from `input` when given.
inline Outcome run_ppcm(const std::string& prefix, const std::string& args, const std::string* input = nullptr) {
  const std::string err_file = temp_path(prefix, "stderr.txt");
  std::string cmd = std::string(PPCM_BINARY) + " " + args + " 2>" + err_file;
  if (input) cmd += " <" + write_file(prefix, "stdin.txt", *input);
  Outcome r;
  FILE* p = popen(cmd.c_str(), "r");
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream e(err_file);
  std::stringstream ss;
  ss << e.rdbuf();
  r.err = ss.str();
  std::remove(err_file.c_str());
  return r;
}

}  // namespace ppcm_test
