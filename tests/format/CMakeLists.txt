# The format check (tests/format/check-format.sh) as a test, so CI runs it with the others.
add_test(NAME format_check COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check-format.sh)
set_tests_properties(format_check PROPERTIES TIMEOUT 60)
