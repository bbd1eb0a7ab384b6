/* Fuzz entry points shared by the libFuzzer targets (clang, build/fuzz/) and the regression
   test (gcc, tests/test_fuzz_regressions.c), so both feed inputs through the same code. */
#ifndef LAVA_FUZZ_H
#define LAVA_FUZZ_H

#include <stddef.h>
#include <stdint.h>

/* Loads data as theme text with lava_theme_load_string and checks what came out: a valid
   theme within every documented limit, or an error "NAME:LINE: ..." that left the caller's
   theme untouched; no file is ever opened. Returns 0, or 1 after printing the broken
   invariant on stderr (the libFuzzer wrapper then aborts, so the input becomes a crash). */
int lava_fuzz_theme(const uint8_t *data, size_t size);

/* Splits data at newlines into an argument vector (after "lavalamp"), parses it twice with
   lava_cli_parse and checks the options are in range and the same both times, or that the
   error is one non-empty line; also runs the --output pattern helpers. 0, or 1 as above. */
int lava_fuzz_cli(const uint8_t *data, size_t size);

#endif
