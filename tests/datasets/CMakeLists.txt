# datasets.*: each public dataset reader on a miniature folder built in the dataset's documented
# layout (stacked video, tar.gz archives, NaN depth, column-major poses, .xlsx), converted and
# checked against the poses, depths and intrinsics written; plus `bodyslam convert` and
# `bodyslam eval depth --preset` on the converted data (cmd_convert.cc and cmd_eval.cc are
# compiled in and driven through CLI11 as main() does).
find_package(LibArchive REQUIRED)
bodyslam_add_test(datasets
  SOURCES test_data.cc xlsx_test.cc scared_test.cc hamlyn_test.cc endoslam_test.cc c3vd_test.cc
          resolve_test.cc cli_test.cc
          ${PROJECT_SOURCE_DIR}/src/bodyslam/exe/cmd_convert.cc
          ${PROJECT_SOURCE_DIR}/src/bodyslam/exe/cmd_eval.cc
          ${PROJECT_SOURCE_DIR}/src/bodyslam/exe/common.cc
  DEPS bodyslam::datasets bodyslam::eval LibArchive::LibArchive CLI11::CLI11
       nlohmann_json::nlohmann_json)
