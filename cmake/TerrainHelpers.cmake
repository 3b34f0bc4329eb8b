# Project-wide CMake helpers: warnings, IDL and protobuf code generation into the build tree.
include_guard(GLOBAL)

# Warnings for the project's own targets (never for generated code).
function(terrain_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wno-unused-parameter)
endfunction()

find_program(TERRAIN_FASTDDSGEN fastddsgen REQUIRED)
find_program(TERRAIN_PROTOC protoc REQUIRED)

set(TERRAIN_GENERATED_DIR ${CMAKE_BINARY_DIR}/generated)
set(TERRAIN_CMAKE_DIR ${CMAKE_CURRENT_LIST_DIR})

# terrain_add_idl_library(<target> IDLS a.idl b.idl ...)
# Runs fastddsgen (with -typeobject, needed by content filters and type-discovering tools) on
# every IDL file into ${TERRAIN_GENERATED_DIR}/terrain_idl and builds a library of the result.
# Discovery announces the TypeObjects but not the XTypes TypeInformation, which other vendors
# reject in Fast DDS 2.9's encoding (Participant::GetTopic, common/transport/src/participant.cpp).
# Consumers include e.g. <terrain_idl/terrain_sensor.h>.
function(terrain_add_idl_library target)
  cmake_parse_arguments(ARG "" "" "IDLS" ${ARGN})
  set(out_dir ${TERRAIN_GENERATED_DIR}/terrain_idl)
  file(MAKE_DIRECTORY ${out_dir})
  set(sources)
  set(outputs)
  set(all_idls)
  set(commands)
  foreach(idl ${ARG_IDLS})
    list(APPEND all_idls ${CMAKE_CURRENT_SOURCE_DIR}/${idl})
    get_filename_component(stem ${idl} NAME_WE)
    list(APPEND outputs
      ${out_dir}/${stem}.h ${out_dir}/${stem}.cxx
      ${out_dir}/${stem}PubSubTypes.h ${out_dir}/${stem}PubSubTypes.cxx
      ${out_dir}/${stem}TypeObject.h ${out_dir}/${stem}TypeObject.cxx)
    list(APPEND sources
      ${out_dir}/${stem}.cxx ${out_dir}/${stem}PubSubTypes.cxx ${out_dir}/${stem}TypeObject.cxx)
    list(APPEND commands
      COMMAND ${TERRAIN_FASTDDSGEN} -typeobject -replace -d ${out_dir}
              -I ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/${idl}
      COMMAND ${CMAKE_COMMAND} -DFILE=${out_dir}/${stem}.cxx
              -P ${TERRAIN_CMAKE_DIR}/StripTypeRegistration.cmake)
  endforeach()
  # One command runs fastddsgen on every file in turn: parallel runs (make -j) on files that
  # include each other were seen to overwrite a shared header with an empty one.
  add_custom_command(
    OUTPUT ${outputs}
    ${commands}
    DEPENDS ${all_idls} ${TERRAIN_CMAKE_DIR}/StripTypeRegistration.cmake
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    COMMENT "fastddsgen ${ARG_IDLS}"
    VERBATIM)
  add_library(${target} ${sources})
  target_include_directories(${target} SYSTEM PUBLIC ${TERRAIN_GENERATED_DIR} ${out_dir})
  target_link_libraries(${target} PUBLIC fastrtps fastcdr)
  # Generated code is not ours to lint.
  target_compile_options(${target} PRIVATE -w)
endfunction()

# terrain_add_proto_library(<target> PROTOS path/relative/to/source/root.proto ... [DEPS targets])
# Generates C++ from .proto files whose imports are relative to the source root, into
# ${TERRAIN_GENERATED_DIR}; consumers include e.g. <common/config/field_options.pb.h>.
function(terrain_add_proto_library target)
  cmake_parse_arguments(ARG "" "" "PROTOS;DEPS" ${ARGN})
  set(sources)
  foreach(proto ${ARG_PROTOS})
    file(RELATIVE_PATH rel ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/${proto})
    get_filename_component(rel_dir ${rel} DIRECTORY)
    get_filename_component(stem ${rel} NAME_WE)
    set(cc ${TERRAIN_GENERATED_DIR}/${rel_dir}/${stem}.pb.cc)
    set(h ${TERRAIN_GENERATED_DIR}/${rel_dir}/${stem}.pb.h)
    add_custom_command(
      OUTPUT ${cc} ${h}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${TERRAIN_GENERATED_DIR}
      COMMAND ${TERRAIN_PROTOC} --cpp_out=${TERRAIN_GENERATED_DIR}
              -I ${CMAKE_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/${rel}
      DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${proto}
      COMMENT "protoc ${rel}"
      VERBATIM)
    list(APPEND sources ${cc})
  endforeach()
  add_library(${target} ${sources})
  target_include_directories(${target} SYSTEM PUBLIC ${TERRAIN_GENERATED_DIR})
  target_link_libraries(${target} PUBLIC protobuf::libprotobuf ${ARG_DEPS})
  target_compile_options(${target} PRIVATE -w)
endfunction()

# terrain_add_gtest(<name> SOURCES ... DEPS ... [LABELS ...] [DOMAIN <id>] [TIMEOUT <s>] [SHARDS <n>])
# One ctest entry per test binary (with SHARDS, n entries <name>_<i>of<n>). DDS tests get a DOMAIN of their own through
# TERRAIN_DDS_DOMAIN, so parallel tests never see each other.
function(terrain_add_gtest name)
  cmake_parse_arguments(ARG "" "DOMAIN;TIMEOUT;SHARDS" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  terrain_set_warnings(${name})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  # A scratch directory of its own in the build tree (GoogleTest's TempDir() honours
  # TEST_TMPDIR), so two builds testing at once never share files under /tmp.
  set(tmp_dir ${CMAKE_BINARY_DIR}/test_tmp/${name})
  file(MAKE_DIRECTORY ${tmp_dir})
  set(env "TERRAIN_SOURCE_DIR=${CMAKE_SOURCE_DIR};TERRAIN_BIN_DIR=${CMAKE_BINARY_DIR}/bin")
  if(ARG_DOMAIN)
    list(APPEND env "TERRAIN_DDS_DOMAIN=${ARG_DOMAIN}")
  endif()
  # SHARDS n: n ctest entries <name>_<i>of<n>, each running every n-th test case (GoogleTest's
  # GTEST_TOTAL_SHARDS / GTEST_SHARD_INDEX), so that ctest -j spreads one long binary over cores.
  set(tests ${name})
  if(ARG_SHARDS AND ARG_SHARDS GREATER 1)
    set(tests "")
    math(EXPR last "${ARG_SHARDS} - 1")
    foreach(i RANGE ${last})
      math(EXPR n "${i} + 1")
      add_test(NAME ${name}_${n}of${ARG_SHARDS} COMMAND ${name} --gtest_color=no)
      set_tests_properties(${name}_${n}of${ARG_SHARDS} PROPERTIES ENVIRONMENT
        "${env};GTEST_TOTAL_SHARDS=${ARG_SHARDS};GTEST_SHARD_INDEX=${i};TEST_TMPDIR=${tmp_dir}/shard${i}")
      file(MAKE_DIRECTORY ${tmp_dir}/shard${i})
      list(APPEND tests ${name}_${n}of${ARG_SHARDS})
    endforeach()
  else()
    add_test(NAME ${name} COMMAND ${name} --gtest_color=no)
    set_tests_properties(${name} PROPERTIES ENVIRONMENT "${env};TEST_TMPDIR=${tmp_dir}")
  endif()
  foreach(test ${tests})
    if(ARG_TIMEOUT)
      set_tests_properties(${test} PROPERTIES TIMEOUT ${ARG_TIMEOUT})
    else()
      set_tests_properties(${test} PROPERTIES TIMEOUT 300)
    endif()
    if(ARG_LABELS)
      set_tests_properties(${test} PROPERTIES LABELS "${ARG_LABELS}")
    endif()
  endforeach()
endfunction()
