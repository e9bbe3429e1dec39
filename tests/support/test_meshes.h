#pragma once

#include <gtest/gtest.h>

#include <string>

#include "uvbrush/io/mesh_io.h"

namespace uvbrush::test {

/// Path of a mesh in ../shared/meshes, or "" when the folder is missing.
std::string shared_mesh_path(const std::string& name);
/// True when running under CI (CI=true): a missing shared mesh is then a failure, not a skip.
bool under_ci();
/// Path to the built uvbrush CLI.
std::string cli_path();
/// Runs a shell command, returns its exit code; stdout goes to *out when given.
int run(const std::string& cmd, std::string* out = nullptr);
/// A fresh temporary folder for one test.
std::string temp_dir(const std::string& tag);

}  // namespace uvbrush::test

/// Loads ../shared/meshes/NAME into `var`; skips loudly when the folder is absent, fails under CI.
#define UVBRUSH_LOAD_SHARED(var, name)                                                         \
  const std::string var##_path = ::uvbrush::test::shared_mesh_path(name);                      \
  if (var##_path.empty()) {                                                                   \
    if (::uvbrush::test::under_ci()) FAIL() << "shared mesh " << name << " missing under CI";  \
    GTEST_SKIP() << "*** SKIPPED: ../shared/meshes/" << name << " not found (shared folder absent) ***"; \
  }                                                                                            \
  const ::uvbrush::io::LoadedMesh var = ::uvbrush::io::load_mesh(var##_path)
