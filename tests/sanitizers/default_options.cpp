// Default options of AddressSanitizer, LeakSanitizer and UndefinedBehaviorSanitizer, linked
// into every executable of a STYLECAST_SANITIZE build (top CMakeLists.txt). The runtimes call
// these hooks before reading ASAN_OPTIONS / LSAN_OPTIONS / UBSAN_OPTIONS, so the environment
// still overrides any of them; without it a test, a process it starts and a fuzzer all run
// with the same settings. Documented in docs/reliability.md.
#ifndef STYLECAST_SANITIZER_DIR
#error "STYLECAST_SANITIZER_DIR must name tests/sanitizers (set by CMake)"
#endif

extern "C" {

// check_initialization_order: static initialisers that read another TU's globals fail.
// detect_stack_use_after_return stays off: it doubles the tests' stack use and time.
const char* __asan_default_options() {
  return "check_initialization_order=1:strict_init_order=1:detect_leaks=1:print_suppressions=0";
}

// Leaks inside the uninstrumented third-party libraries only (libtorch, OpenBLAS, ...): each
// entry of the file says why. Never a frame of ours.
const char* __lsan_default_options() { return "suppressions=" STYLECAST_SANITIZER_DIR "/lsan.supp:print_suppressions=0"; }

const char* __ubsan_default_options() { return "print_stacktrace=1:halt_on_error=1:report_error_type=1"; }

}  // extern "C"
