/* Linked into sanitizer builds only: dlclose does nothing, so libraries that SDL and Mesa
   unload at exit stay mapped and LeakSanitizer can name them (and tests/lsan.supp match). */
#include <stddef.h>

int dlclose(void *handle);

int dlclose(void *handle)
{
    (void)handle;
    return 0;
}
