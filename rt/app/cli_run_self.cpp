// run_self(): runs this very binary with other arguments (fork + exec), for the subcommands that
// chain other subcommands (`sylva demo`, `sylva study`), so they exercise exactly what a user runs.
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "rt/app/cli.hpp"

namespace sylva::cli {

int run_self(const std::vector<std::string>& args, const std::string& log_path) {
  std::error_code ec;
  const std::string self = std::filesystem::read_symlink("/proc/self/exe", ec).string();
  if (ec) return kExitFailure;
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(self.c_str()));
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  std::fflush(stdout);
  std::fflush(stderr);
  const pid_t pid = fork();
  if (pid < 0) return kExitFailure;
  if (pid == 0) {
    if (!log_path.empty()) {
      const int fd = open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
      if (fd < 0) _exit(126);
      dup2(fd, STDOUT_FILENO);
      dup2(fd, STDERR_FILENO);
    }
    execv(self.c_str(), argv.data());
    _exit(127);
  }
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) return kExitFailure;
  return WIFEXITED(status) ? WEXITSTATUS(status) : kExitFailure;
}

}  // namespace sylva::cli
