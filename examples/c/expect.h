/* What the example programs share: a bad call must fail with an error code and a message. */
#ifndef BRUME_EXAMPLE_EXPECT_H
#define BRUME_EXAMPLE_EXPECT_H
#include "brume.h"
#include <stdio.h>

static int expect_error(int32_t code, const char *what) {
    if (code == BRUME_OK || brume_last_error()[0] == '\0') {
        fprintf(stderr, "%s: expected an error with a message, got %d\n", what, code);
        return 1;
    }
    printf("ok: %s -> %d: %s\n", what, code, brume_last_error());
    return 0;
}

#endif
