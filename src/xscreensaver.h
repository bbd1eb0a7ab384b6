/* The user's xscreensaver list (`lavalamp --xscreensaver-add`). */
#ifndef LAVA_XSCREENSAVER_H
#define LAVA_XSCREENSAVER_H

#include <stddef.h>

/* Adds "GL: COMMAND --root" first to the `programs` list of user_file (~/.xscreensaver),
   keeping every other byte; without the file, writes one whose list is that of the first
   readable file of defaults (NULL-terminated: xscreensaver's app-defaults) with the lamp
   first. 0 done (msg says what), 1 already listed, -1 with a reason. */
int lava_xscreensaver_add(const char *user_file, const char *const *defaults, const char *command,
                          char *msg, size_t n);

#endif
