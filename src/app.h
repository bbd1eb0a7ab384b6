/* The lavalamp program behind main(): options in, exit status out (0 fine, 1 failure,
   2 bad command line or an explicitly requested backend that cannot be used). */
#ifndef LAVA_APP_H
#define LAVA_APP_H

int lava_app_main(int argc, char **argv);

#endif
