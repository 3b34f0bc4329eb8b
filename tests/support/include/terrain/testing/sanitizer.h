#pragma once
// Whether this test binary is built with AddressSanitizer (the CI's sanitizer stage,
// tests/sanitize/run-ci-sanitizers.sh): TERRAIN_UNDER_ASAN is defined to 1 under gcc's
// -fsanitize=address (__SANITIZE_ADDRESS__) and clang's (__has_feature(address_sanitizer)).
// Tests use it to skip or shrink work that exercises computation rather than input handling
// and costs 10-50 times its Release time under ASan; the full work runs in the Release stage.
#if defined(__SANITIZE_ADDRESS__)
#define TERRAIN_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define TERRAIN_UNDER_ASAN 1
#endif
#endif

namespace terrain {
namespace testing {

// True in a binary built with AddressSanitizer.
constexpr bool kUnderAddressSanitizer =
#ifdef TERRAIN_UNDER_ASAN
    true;
#else
    false;
#endif

}  // namespace testing
}  // namespace terrain
