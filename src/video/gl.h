/* The one place the renderer gets its GL declarations: GLEW for the SDL (GLX) module, plain
   prototypes for the OSMesa module, whose library exports every entry point itself. */
#ifndef LAVA_VIDEO_GL_H
#define LAVA_VIDEO_GL_H

#ifdef LAVA_GL_GLEW
#include <GL/glew.h>
#else
/* GLEW cannot load pointers from OSMesa (glewInit fails there); libOSMesa exports them. */
#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/gl.h>
#include <GL/glext.h>
#endif

#endif
