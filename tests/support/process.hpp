// Child processes for integration tests: start a binary with its output in a log file, check it
// is alive, stop it (SIGTERM, then SIGKILL after 10 s); run a shell command and capture its output.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

namespace sai::test {

struct Proc {
  pid_t pid = -1;
  Proc() = default;
  Proc(const Proc&) = delete;
  Proc& operator=(const Proc&) = delete;
  void start(const std::vector<std::string>& argv, const std::filesystem::path& log) {
    pid = fork();
    if (pid == 0) {
      FILE* f = std::fopen(log.c_str(), "w");
      if (f != nullptr) {
        dup2(fileno(f), 1);
        dup2(fileno(f), 2);
      }
      std::vector<char*> a;
      for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
      a.push_back(nullptr);
      execv(a[0], a.data());
      _exit(127);
    }
  }
  bool alive() const {
    if (pid <= 0) return false;
    int st = 0;
    return waitpid(pid, &st, WNOHANG) == 0;
  }
  // Waits up to timeout_s for the process to exit by itself; its exit status (128 + signal) or -1.
  int wait_exit(double timeout_s) {
    int st = 0;
    for (int i = 0; i < static_cast<int>(timeout_s * 20); ++i) {
      if (waitpid(pid, &st, WNOHANG) == pid) {
        pid = -1;
        return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return -1;
  }
  // Sends `sig`, waits 10 s, then kills: the exit status, 128 + signal, or -1 when killed.
  int stop(int sig = SIGTERM) {
    if (pid <= 0) return -1;
    kill(pid, sig);
    const int rc = wait_exit(10.0);
    if (rc >= 0) return rc;
    kill(pid, SIGKILL);
    int st = 0;
    waitpid(pid, &st, 0);
    pid = -1;
    return -1;
  }
  ~Proc() {
    if (pid > 0) stop(SIGKILL);
  }
};

// stdout + stderr of `cmd` run by the shell; its exit status in *rc (-1 if it did not exit).
inline std::string run_cmd(const std::string& cmd, int* rc = nullptr) {
  std::string out;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (p == nullptr) return out;
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), buf.size(), p) != nullptr) out += buf.data();
  const int st = pclose(p);
  if (rc != nullptr) *rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return out;
}

inline std::string slurp(const std::filesystem::path& f) {
  std::string s;
  FILE* p = std::fopen(f.c_str(), "r");
  if (p == nullptr) return s;
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), buf.size(), p) != nullptr) s += buf.data();
  std::fclose(p);
  return s;
}

// The logs of a failed process test: DIR/rt.log (sai-rt) and DIR/host.log (sai-host).
inline void print_process_logs(const std::filesystem::path& dir) {
  std::printf("--- sai-rt log ---\n%s\n--- sai-host log ---\n%s\n", slurp(dir / "rt.log").c_str(),
              slurp(dir / "host.log").c_str());
}

// Base fixture of the tests that run sai-rt / sai-host: a fresh folder per test (logs, sockets:
// rt_ep_ / op_ep_ are ipc endpoints in it; mode 0700, as sai-rt requires of its ipc folder),
// and at the end the processes are stopped, their logs
// printed if the test failed, and the folder removed.
class ProcessTest : public ::testing::Test {
 protected:
  explicit ProcessTest(std::string prefix) : prefix_(std::move(prefix)) {}
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           (prefix_ + "_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    std::filesystem::permissions(dir_, std::filesystem::perms::owner_all,
                                 std::filesystem::perm_options::replace);
    rt_ep_ = "ipc://" + (dir_ / "rt").string();
    op_ep_ = "ipc://" + (dir_ / "op").string();
  }
  void TearDown() override {
    host_.stop();
    rt_.stop();
    if (HasFailure()) print_process_logs(dir_);
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  std::filesystem::path dir_;
  std::string rt_ep_, op_ep_;
  Proc rt_, host_;

 private:
  std::string prefix_;
};

}  // namespace sai::test
