// A missing file or folder is dshumanoid::FileNotFound (the bindings raise it as FileNotFoundError)
// from every loader, naming the path; it is still a std::invalid_argument for C++ callers.

#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "dshumanoid/collision/mesh_io.hpp"
#include "dshumanoid/control/controller.hpp"
#include "dshumanoid/control/robot_description.hpp"
#include "dshumanoid/ds/lpv_ds_io.hpp"
#include "dshumanoid/io/file_not_found.hpp"
#include "dshumanoid/io/yaml_checks.hpp"
#include "dshumanoid/model/urdf_loader.hpp"

namespace {

TEST(FileNotFound, EveryLoaderThrowsItNamingThePath) {
  const std::string missing = (std::filesystem::temp_directory_path() / "dsh_no_such_path_4711").string();
  ASSERT_FALSE(std::filesystem::exists(missing));
  const std::vector<std::pair<const char*, std::function<void()>>> loaders = {
      {"load_urdf_file", [&] { dshumanoid::load_urdf_file(missing + ".urdf"); }},
      {"read_stl", [&] { dshumanoid::read_stl(missing + ".stl"); }},
      {"read_yaml_file", [&] { dshumanoid::read_yaml_file(missing + ".yaml", "settings"); }},
      {"robot_description_from_yaml_file", [&] { dshumanoid::robot_description_from_yaml_file(missing + ".yaml"); }},
      {"grasp_settings_from_yaml_file", [&] { dshumanoid::grasp_settings_from_yaml_file(missing + ".yaml"); }},
      {"load_lpv_ds (file)", [&] { dshumanoid::load_lpv_ds(missing + ".yml"); }},
      {"load_lpv_ds (folder)", [&] { dshumanoid::load_lpv_ds(missing); }},
      {"load_lpv_ds_text_folder", [&] { dshumanoid::load_lpv_ds_text_folder(missing); }},
      {"load_lpv_ds_ds_opt_yaml", [&] { dshumanoid::load_lpv_ds_ds_opt_yaml(missing + ".yml"); }},
      {"load_lpv_ds_yaml", [&] { dshumanoid::load_lpv_ds_yaml(missing + ".yml"); }},
  };
  for (const auto& [name, load] : loaders) {
    try {
      load();
      ADD_FAILURE() << name << ": no exception";
    } catch (const dshumanoid::FileNotFound& e) {
      EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << name << ": " << e.what();
      const std::invalid_argument& as_bad_input = e;  // C++ callers catch it with the other bad input
      EXPECT_STREQ(as_bad_input.what(), e.what());
    } catch (const std::exception& e) {
      ADD_FAILURE() << name << ": " << typeid(e).name() << " instead of FileNotFound: " << e.what();
    }
  }
}

}  // namespace
