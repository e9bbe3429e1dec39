#include "test_meshes.h"

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <unistd.h>
#include <filesystem>

namespace uvbrush::test {

std::string shared_mesh_path(const std::string& name) {
  const std::filesystem::path p = std::filesystem::path(UVBRUSH_MESH_DIR) / name;
  return std::filesystem::exists(p) ? p.string() : std::string();
}

bool under_ci() {
  const char* ci = std::getenv("CI");
  return ci && std::string(ci) == "true";
}

std::string cli_path() { return UVBRUSH_CLI; }

int run(const std::string& cmd, std::string* out) {
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return -1;
  std::array<char, 4096> buf{};
  std::string text;
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) text.append(buf.data(), n);
  const int status = ::pclose(p);
  if (out) *out = text;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string temp_dir(const std::string& tag) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::filesystem::path p = std::filesystem::temp_directory_path() /
                            ("uvbrush-test-" + tag + "-" + (info ? std::string(info->name()) : "x") + "-" +
                             std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p.string();
}

}  // namespace uvbrush::test
