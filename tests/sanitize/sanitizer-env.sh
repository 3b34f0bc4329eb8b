# Sourced (not run) by run-sanitized-tests.sh and run-ci-sanitizers.sh: the sanitizer runtime
# options of the test suite under ASan + UBSan. Needs SOURCE_DIR (the source root).
# The reasons are in tests/sanitize/README.md. new_delete_type_mismatch=0: Debian's libfastrtps
# 2.9 deletes its StatisticsReaderImpl (64 bytes) through RTPSReader's sized delete (56 bytes)
# when any DataReader is deleted; that bug is inside the prebuilt library (not fixable here, and
# ASan suppressions cannot name this error kind).
: "${SOURCE_DIR:?sanitizer-env.sh needs SOURCE_DIR}"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=0:check_initialization_order=1:new_delete_type_mismatch=0:suppressions=$SOURCE_DIR/tests/sanitize/asan.supp"
export LSAN_OPTIONS="suppressions=$SOURCE_DIR/tests/sanitize/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:suppressions=$SOURCE_DIR/tests/sanitize/ubsan.supp"
