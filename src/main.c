/* lavalamp's entry point; everything else lives in app.c so tests can link the whole core. */
#include "app.h"

int main(int argc, char **argv)
{
    return lava_app_main(argc, argv);
}
