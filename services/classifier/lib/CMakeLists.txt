# terrain_classifier: per-block terrain classification (Random Trees, RBF-SVM baseline), the CRF
# over adjacent blocks with loopy belief propagation, model files and evaluation.
# Pure library: no DDS headers.
find_package(nlohmann_json 3 REQUIRED)

terrain_add_proto_library(terrain_classifier_proto
  PROTOS classifier_options.proto
  DEPS terrain_config_proto)

add_library(terrain_classifier
  src/features.cpp
  src/classifier.cpp
  src/crf.cpp
  src/evaluation.cpp
  src/model.cpp
  src/region_labeller.cpp
  src/synthetic.cpp)
target_include_directories(terrain_classifier PUBLIC include)
target_link_libraries(terrain_classifier
  PUBLIC terrain_classifier_proto terrain_classes terrain_map_types opencv_core opencv_ml
  PRIVATE terrain_core terrain_config opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json)
terrain_set_warnings(terrain_classifier)
