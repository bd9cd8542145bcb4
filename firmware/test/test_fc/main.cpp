// doctest main for the host unit tests of firmware/lib/fc (`pio test -e native`).
#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest.h>

int main(int argc, char **argv) {
  doctest::Context context;
  // PlatformIO parses doctest's per-test output and decides pass/fail itself: without
  // these it reports "SKIPPED, 0 test cases".
  context.setOption("success", true);
  context.setOption("no-exitcode", true);
  context.applyCommandLine(argc, argv);
  return context.run();
}
