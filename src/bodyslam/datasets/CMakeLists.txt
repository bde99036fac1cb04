# datasets: readers of the public endoscopic datasets' own on-disk layouts (SCARED, Hamlyn,
# EndoSLAM, C3VD) that convert them to the sequence format (`bodyslam convert`). No torch.
# Archives (SCARED's .tar.gz, EndoSLAM's .xlsx zip) through libarchive (Debian libarchive-dev);
# the .xlsx XML through tinyxml2 (Debian libtinyxml2-dev).
find_package(LibArchive REQUIRED)
find_package(tinyxml2 REQUIRED)
bodyslam_add_library(datasets
  SOURCES archive.cc xlsx.cc convert_util.cc scared.cc hamlyn.cc endoslam.cc c3vd.cc datasets.cc
  DEPS bodyslam::core bodyslam::geometry bodyslam::io Eigen3::Eigen ${OpenCV_LIBS} yaml-cpp
       nlohmann_json::nlohmann_json LibArchive::LibArchive tinyxml2::tinyxml2)
