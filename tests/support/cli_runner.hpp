// Running the `gaitsynth` binary as a user does, for the command-line tests of every layer: a
// scratch directory of files, the command's exit code, standard output and standard error.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

namespace gaitsynth::test {

struct CommandRun {
  int code = -1;  // the exit code; -1 when the process did not exit normally
  std::string out, err;
};

// A scratch directory named after `tag` and the process, removed at destruction.
class CliSandbox {
 public:
  explicit CliSandbox(const std::string& tag)
      : dir_(std::filesystem::temp_directory_path() / ("gaitsynth_" + tag + "_" + std::to_string(::getpid()))) {
    std::filesystem::create_directories(dir_);
  }
  ~CliSandbox() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  CliSandbox(const CliSandbox&) = delete;
  CliSandbox& operator=(const CliSandbox&) = delete;

  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  void write(const std::string& name, const std::string& text) const { std::ofstream(dir_ / name) << text; }
  std::string read_text(const std::string& name) const {
    std::ifstream in(dir_ / name);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  std::vector<std::uint8_t> read_bytes(const std::string& name) const {
    std::ifstream in(dir_ / name, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  }

  // `binary args` through the shell (args are shell words), stdout captured, stderr via a file.
  CommandRun run(const std::string& binary, const std::string& args) const {
    const std::string err = path("stderr.txt");
    const std::string command = binary + " " + args + " 2>" + err;
    CommandRun r;
    FILE* pipe = ::popen(command.c_str(), "r");
    if (!pipe) return r;
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, pipe)) > 0) r.out.append(buf, n);
    const int status = ::pclose(pipe);
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.err = read_text("stderr.txt");
    return r;
  }

 private:
  std::filesystem::path dir_;
};

}  // namespace gaitsynth::test
