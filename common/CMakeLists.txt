add_subdirectory(core)
add_subdirectory(config)
add_subdirectory(classes)
add_subdirectory(transport)
