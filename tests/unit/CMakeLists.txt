# Unit tests of the common libraries (one binary per library). Stage libraries register their
# own tests from their CMakeLists (see docs/CONVENTIONS.md).
terrain_add_gtest(core_test SOURCES core_test.cpp DEPS terrain_core LABELS asan)
terrain_add_gtest(config_test SOURCES config_test.cpp
  DEPS terrain_config terrain_config_proto terrain_transport_proto LABELS asan)
terrain_add_gtest(classes_test SOURCES classes_test.cpp DEPS terrain_classes LABELS asan)
# The in-process Bus node unit tests run on (no network, no domain).
terrain_add_gtest(in_process_bus_test SOURCES in_process_bus_test.cpp DEPS terrain_transport LABELS asan)
# Replica liveness (terrain/heartbeat over a real participant) and ring succession.
terrain_add_gtest(service_test SOURCES service_test.cpp
  DEPS terrain_service terrain_test_support DOMAIN 54 LABELS dds)
