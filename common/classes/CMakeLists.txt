# terrain_classes: the stable terrain class catalogues (outdoor, indoor).
add_library(terrain_classes src/catalogue.cpp)
target_include_directories(terrain_classes PUBLIC include)
terrain_set_warnings(terrain_classes)
