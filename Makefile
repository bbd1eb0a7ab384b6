# lavalamp: one GNU make build. Everything it writes goes under $(BUILD).
# `make run` and `make check` first install missing packages (packaging/install-deps.sh).

PREFIX      ?= /usr/local
exec_prefix ?= $(PREFIX)
bindir      ?= $(exec_prefix)/bin
libdir      ?= $(exec_prefix)/lib
libexecdir  ?= $(exec_prefix)/libexec
datarootdir ?= $(PREFIX)/share
datadir     ?= $(datarootdir)
mandir      ?= $(datarootdir)/man
DESTDIR     ?=

VERSION := 0.1.0
PKG_CONFIG ?= pkg-config
CXX ?= c++

ifeq ($(SANITIZE),1)
BUILD ?= build/sanitize
SAN_FLAGS := -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer
else
BUILD ?= build
SAN_FLAGS :=
endif
B := $(BUILD)
# Sanitizer builds keep every library mapped to the end, so leak reports can name them.
SAN_KEEP := $(if $(filter 1,$(SANITIZE)),$(B)/obj/tests/support/keep_loaded.o)

CFLAGS   ?= -O2 -g
CXXFLAGS ?= -O2 -g
WARN_C   := -std=c11 -Wall -Wextra -Werror
WARN_CXX := -std=c++17 -Wall -Wextra -Werror
CPPFLAGS_ALL := -Iinclude -Isrc -D_DEFAULT_SOURCE -D_XOPEN_SOURCE=700 -MMD -MP $(CPPFLAGS)
PIC := -fPIC -fvisibility=hidden

# Compiled-in places: where the program is installed. The build tree is found at run time
# (src/paths.c, from the mark below), so no build path is compiled into the program and
# two builds of the same source give the same files. Tests and the benchmark are told
# where the trees are.
PATH_DEFS := -DLAVA_VERSION='"$(VERSION)"' \
	-DLAVA_BINDIR='"$(bindir)"' \
	-DLAVA_LIBEXECDIR='"$(libexecdir)"' \
	-DLAVA_LIBDIR='"$(libdir)/lavalamp"' \
	-DLAVA_DATADIR='"$(datadir)/lavalamp"'
TREE_DEFS := -DLAVA_SOURCE_DIR='"$(abspath .)"' -DLAVA_TEST_BUILD_DIR='"$(abspath $(B))"'
BUILD_MARK := $(B)/lavalamp-build-tree

pc_cflags = $(shell $(PKG_CONFIG) --cflags $(1))
pc_libs   = $(shell $(PKG_CONFIG) --libs $(1))

# ---- Sources ------------------------------------------------------------------------------
CORE_SRCS   := $(filter-out src/main.c,$(wildcard src/*.c))
CORE_OBJS   := $(CORE_SRCS:%.c=$(B)/obj/%.o)
MAIN_OBJ    := $(B)/obj/src/main.o
CORE_LIB    := $(B)/libcore.a
CORE_PKGS   := libconfig libpng
CORE_LIBS    = $(call pc_libs,$(CORE_PKGS)) -ldl -lm -pthread

RENDER_SRCS := $(wildcard src/video/render*.c)
VIDEO_SDL_OBJS    := $(RENDER_SRCS:%.c=$(B)/obj/sdl/%.o) \
                     $(patsubst %.c,$(B)/obj/sdl/%.o,$(wildcard src/video/platform_sdl*.c))
VIDEO_OSMESA_OBJS := $(RENDER_SRCS:%.c=$(B)/obj/osmesa/%.o) $(B)/obj/osmesa/src/video/platform_osmesa.o
VIDEO_EGL_OBJS    := $(RENDER_SRCS:%.c=$(B)/obj/egl/%.o) $(B)/obj/egl/src/video/platform_egl.o
VIDEO_MODULES := $(B)/video/sdl.so $(B)/video/osmesa.so $(B)/video/egl.so

BACKEND_NAMES := $(notdir $(patsubst %/,%,$(wildcard backends/*/)))
BACKENDS      := $(BACKEND_NAMES:%=$(B)/backends/%.so)

TEST_SRCS    := $(wildcard tests/test_*.c)
TESTS        := $(TEST_SRCS:tests/%.c=$(B)/tests/%)
FIXTURE_SRCS := $(wildcard tests/fixtures/*.c)
FIXTURES     := $(FIXTURE_SRCS:tests/fixtures/%.c=$(B)/tests/fixtures/%.so)

PROGRAM := $(B)/lavalamp

# The icon is the default lamp as the program draws it, at the icon theme's usual sizes:
# seed 1 after 100 simulated seconds (blobs on their way up), the low level (the same lamp
# at these sizes, a third of the time). Only the tree's own theme, backends and modules.
ICON_SIZES := 16 22 24 32 48 64 128 256
ICONS := $(ICON_SIZES:%=$(B)/icons/%.png)

.PHONY: all run check test deps install uninstall clean bench
all: $(PROGRAM) $(VIDEO_MODULES) $(BACKENDS) $(BUILD_MARK) $(ICONS)

# The mark that says "this is a build tree" to the programs in it, with the source's path.
$(BUILD_MARK): $(if $(filter $(abspath .),$(file <$(BUILD_MARK))),,FORCE)
	@mkdir -p $(@D)
	@echo '$(abspath .)' >$@
.PHONY: FORCE
FORCE:

deps:
	@sh packaging/install-deps.sh

# Recursive so that pkg-config is asked only after the packages are in place.
run: deps
	@$(MAKE) --no-print-directory all
	@sh packaging/run.sh $(PROGRAM)

check: deps
	@$(MAKE) --no-print-directory test

test: all $(TESTS) $(FIXTURES)
	@BUILD=$(B) SANITIZE=$(SANITIZE) sh tests/run.sh $(TESTS)

# Draws tests/ref/looks/*.png anew from this build: for a change in the look that is meant.
.PHONY: looks-ref
looks-ref: all $(B)/tests/test_looks $(FIXTURES)
	@LAVA_LOOKS_UPDATE=1 $(B)/tests/test_looks

# ---- Core program -------------------------------------------------------------------------
$(B)/obj/src/%.o: src/%.c
	@mkdir -p $(@D)
	$(CC) $(WARN_C) $(CFLAGS) $(SAN_FLAGS) $(CPPFLAGS_ALL) $(PATH_DEFS) $(call pc_cflags,$(CORE_PKGS)) -c $< -o $@

$(CORE_LIB): $(CORE_OBJS)
	@mkdir -p $(@D)
	rm -f $@ && $(AR) rcs $@ $^

$(PROGRAM): $(MAIN_OBJ) $(CORE_LIB) $(SAN_KEEP)
	$(CC) $(SAN_FLAGS) $(LDFLAGS) -rdynamic $^ -o $@ $(CORE_LIBS)

# ---- Video modules: the same renderer built against GLEW (SDL, EGL) and OSMesa -----------
$(B)/obj/sdl/%.o: %.c
	@mkdir -p $(@D)
	$(CC) $(WARN_C) $(CFLAGS) $(SAN_FLAGS) $(PIC) $(CPPFLAGS_ALL) -DLAVA_GL_GLEW $(call pc_cflags,sdl2 glew) -c $< -o $@

$(B)/obj/osmesa/%.o: %.c
	@mkdir -p $(@D)
	$(CC) $(WARN_C) $(CFLAGS) $(SAN_FLAGS) $(PIC) $(CPPFLAGS_ALL) -DLAVA_GL_OSMESA $(call pc_cflags,osmesa) -c $< -o $@

$(B)/obj/egl/%.o: %.c
	@mkdir -p $(@D)
	$(CC) $(WARN_C) $(CFLAGS) $(SAN_FLAGS) $(PIC) $(CPPFLAGS_ALL) -DLAVA_GL_GLEW $(call pc_cflags,egl glew) -c $< -o $@

$(B)/video/egl.so: $(VIDEO_EGL_OBJS)
	@mkdir -p $(@D)
	$(CC) $(SAN_FLAGS) $(LDFLAGS) -shared $^ -o $@ $(call pc_libs,egl glew) -lGL -lm

$(B)/video/sdl.so: $(VIDEO_SDL_OBJS)
	@mkdir -p $(@D)
	$(CC) $(SAN_FLAGS) $(LDFLAGS) -shared $^ -o $@ $(call pc_libs,sdl2 glew) -lGL -lXrandr -lXext -lX11 -lm

$(B)/video/osmesa.so: $(VIDEO_OSMESA_OBJS)
	@mkdir -p $(@D)
	$(CC) $(SAN_FLAGS) $(LDFLAGS) -shared $^ -o $@ $(call pc_libs,osmesa) -lm

# ---- Backends: backends/NAME/*.c|*.cpp -> $(B)/backends/NAME.so ---------------------------
# The loader refuses plugins writable by group or others, so the build never leaves them so.
$(B)/obj/backends/%.o: backends/%.c
	@mkdir -p $(@D)
	$(CC) $(WARN_C) $(CFLAGS) $(SAN_FLAGS) $(PIC) $(CPPFLAGS_ALL) -c $< -o $@

$(B)/obj/backends/%.o: backends/%.cpp
	@mkdir -p $(@D)
	$(CXX) $(WARN_CXX) $(CXXFLAGS) $(SAN_FLAGS) $(PIC) $(CPPFLAGS_ALL) $(call pc_cflags,box2d) -c $< -o $@

backend_objs = $(patsubst %.cpp,$(B)/obj/%.o,$(patsubst %.c,$(B)/obj/%.o,$(wildcard backends/$(1)/*.c backends/$(1)/*.cpp)))
backend_libs = $(if $(wildcard backends/$(1)/*.cpp),$(call pc_libs,box2d) -lstdc++,) -lm

define backend_rule
$(B)/backends/$(1).so: $(call backend_objs,$(1))
	@mkdir -p $$(@D)
	$$(CC) $$(SAN_FLAGS) $$(LDFLAGS) -shared $$^ -o $$@ $(call backend_libs,$(1))
	@chmod go-w $$@ $$(@D)
endef
$(foreach name,$(BACKEND_NAMES),$(eval $(call backend_rule,$(name))))

# ---- Tests --------------------------------------------------------------------------------
$(B)/obj/tests/%.o: tests/%.c
	@mkdir -p $(@D)
	$(CC) $(WARN_C) $(CFLAGS) $(SAN_FLAGS) $(CPPFLAGS_ALL) $(PATH_DEFS) $(TREE_DEFS) $(call pc_cflags,cmocka $(CORE_PKGS)) -c $< -o $@

$(B)/tests/%: $(B)/obj/tests/%.o $(CORE_LIB) $(SAN_KEEP)
	@mkdir -p $(@D)
	$(CC) $(SAN_FLAGS) $(LDFLAGS) -rdynamic $^ -o $@ $(call pc_libs,cmocka) $(CORE_LIBS)

$(B)/obj/tests/support/%.o: tests/support/%.c
	@mkdir -p $(@D)
	$(CC) $(WARN_C) $(CFLAGS) $(CPPFLAGS_ALL) -c $< -o $@

# The desktop tests' Xlib helper (windows, keys, screenshots); never sanitized: it is a tool,
# not the code under test.
XTOOL := $(B)/tests/support/xtool
test: $(XTOOL)
$(XTOOL): tests/support/xtool.c src/image.c src/image.h src/files.c src/files.h
	@mkdir -p $(@D)
	$(CC) $(WARN_C) $(CFLAGS) $(CPPFLAGS_ALL) $(call pc_cflags,libpng x11 xext) tests/support/xtool.c \
		src/image.c src/files.c -o $@ $(call pc_libs,libpng x11 xext) -lXrandr

$(B)/obj/tests/fixtures/%.o: tests/fixtures/%.c
	@mkdir -p $(@D)
	$(CC) $(WARN_C) $(CFLAGS) $(SAN_FLAGS) $(PIC) $(CPPFLAGS_ALL) -c $< -o $@

$(B)/tests/fixtures/%.so: $(B)/obj/tests/fixtures/%.o
	@mkdir -p $(@D)
	$(CC) $(SAN_FLAGS) $(LDFLAGS) -shared $^ -o $@ -lm
	@chmod go-w $@ $(@D)

# ---- Benchmark: `make bench` (BENCH=quick for the short run CI uses) ----------------------
BENCH ?= full
BENCH_PROGRAM := $(B)/bench/lavabench

$(B)/obj/bench/%.o: bench/%.c
	@mkdir -p $(@D)
	$(CC) $(WARN_C) $(CFLAGS) $(SAN_FLAGS) $(CPPFLAGS_ALL) $(PATH_DEFS) $(TREE_DEFS) $(call pc_cflags,$(CORE_PKGS)) -c $< -o $@

# With the renderer's bitmap font for the plot's labels (it has no GL in it).
BENCH_OBJS := $(patsubst %,$(B)/obj/bench/%.o,bench costs earlier plan report scene accuracy stats surface_error plot render_font demand reference)

$(B)/obj/bench/render_font.o: src/video/render_font.c
	@mkdir -p $(@D)
	$(CC) $(WARN_C) $(CFLAGS) $(SAN_FLAGS) $(CPPFLAGS_ALL) -c $< -o $@

$(BENCH_PROGRAM): $(BENCH_OBJS) $(CORE_LIB)
	@mkdir -p $(@D)
	$(CC) $(SAN_FLAGS) $(LDFLAGS) -rdynamic $^ -o $@ $(CORE_LIBS)

# BENCH=quick must fit CI's two minutes: its desktop lamps warm 5 s (a smoke test, not figures),
# and it writes under $(B)/bench/results-quick, never over the tracked bench/results and doc.
# The lamps it runs see no user or installed themes (tests/lib/isolate.sh).
BENCH_OUT = $(if $(filter quick,$(BENCH)),$(B)/bench/results-quick,bench/results)
bench: all $(BENCH_PROGRAM)
	@mkdir -p $(BENCH_OUT)
	BUILD=$(B) sh tests/lib/run-isolated.sh $(BENCH_PROGRAM) \
		$(if $(filter quick,$(BENCH)),--quick,--doc docs/BENCHMARKS.md) --out $(BENCH_OUT)
	@$(MAKE) --no-print-directory bench-desktop OUT=$(BENCH_OUT) $(if $(filter quick,$(BENCH)),SECONDS_EACH=2 WARMUP=2 LAVALITE_WARMUP=2)

# Windowed frame rate and CPU against xscreensaver's lavalite in one private Xvfb; the shim
# counts the peer's buffer swaps (bench/desktop.sh).
.PHONY: bench-desktop
SWAPCOUNT := $(B)/bench/swapcount.so
$(SWAPCOUNT): bench/swapcount.c
	@mkdir -p $(@D)
	$(CC) $(WARN_C) -O2 -fPIC -shared $< -o $@ -ldl

bench-desktop: all $(SWAPCOUNT)
	@BUILD=$(B) OUT=$(or $(OUT),bench/results) SECONDS_EACH=$(or $(SECONDS_EACH),10) \
		WARMUP=$(or $(WARMUP),5) sh bench/desktop.sh

$(B)/icons/%.png: $(PROGRAM) $(VIDEO_MODULES) $(BACKENDS) $(BUILD_MARK) themes/astro.cfg
	@mkdir -p $(@D)
	@# (A sanitizer build's leak report would fail the build: the tests judge leaks.)
	env -u LAVALAMP_BACKEND_PATH ASAN_OPTIONS=detect_leaks=0 $(PROGRAM) --headless --theme themes/astro.cfg --size $*x$* \
		--quality low --seed 1 --frames 1 --rate 1 --time-scale 100 --output $@ >/dev/null

# ---- Install ------------------------------------------------------------------------------
# Every file `make install` lays out, and nothing else: `make uninstall` removes exactly these
# (then the directories that are left empty). tests/install.sh checks both.
THEMES := $(wildcard themes/*.cfg)
XSS_DIR  := $(libexecdir)/xscreensaver
XSS_XML  := $(datadir)/xscreensaver/config/lavalamp.xml
APP_DIR  := $(datadir)/applications
MAN6_DIR := $(mandir)/man6
ICON_DIR := $(datadir)/icons/hicolor
METAINFO := $(datadir)/metainfo/io.github.lavalamp.metainfo.xml
INSTALLED := $(bindir)/lavalamp $(XSS_DIR)/lavalamp \
	$(foreach n,$(ICON_SIZES),$(ICON_DIR)/$(n)x$(n)/apps/lavalamp.png) $(METAINFO) \
	$(BACKEND_NAMES:%=$(libdir)/lavalamp/backends/%.so) \
	$(libdir)/lavalamp/video/sdl.so $(libdir)/lavalamp/video/osmesa.so \
	$(libdir)/lavalamp/video/egl.so \
	$(THEMES:themes/%=$(datadir)/lavalamp/themes/%) $(XSS_XML) \
	$(APP_DIR)/lavalamp.desktop $(APP_DIR)/screensavers/lavalamp.desktop \
	$(MAN6_DIR)/lavalamp.6

# The installed directories are compiled into paths.c, so a new PREFIX (or bindir, libdir...)
# rebuilds it: `make && make install PREFIX=/usr` must not install a /usr/local program.
PATHS_STAMP := $(B)/paths.stamp
ifneq ($(file <$(PATHS_STAMP)),$(PATH_DEFS))
$(shell mkdir -p $(B))
$(file >$(PATHS_STAMP),$(PATH_DEFS))
endif
$(B)/obj/src/paths.o: $(PATHS_STAMP)

install: all
	install -d $(DESTDIR)$(bindir) $(DESTDIR)$(XSS_DIR) $(DESTDIR)$(libdir)/lavalamp/backends \
		$(DESTDIR)$(libdir)/lavalamp/video $(DESTDIR)$(datadir)/lavalamp/themes \
		$(DESTDIR)$(dir $(XSS_XML)) $(DESTDIR)$(APP_DIR)/screensavers $(DESTDIR)$(MAN6_DIR)
	install -m 755 $(PROGRAM) $(DESTDIR)$(bindir)/lavalamp
	@# The same program where the daemon looks for hacks: a relative link to the one in
	@# bindir (paths.c finds its files from the link's target).
	ln -sf $(shell realpath -m --relative-to=$(XSS_DIR) $(bindir)/lavalamp) \
		$(DESTDIR)$(XSS_DIR)/lavalamp
	$(foreach n,$(ICON_SIZES),install -D -m 644 $(B)/icons/$(n).png \
		$(DESTDIR)$(ICON_DIR)/$(n)x$(n)/apps/lavalamp.png;)
	install -D -m 644 packaging/lavalamp.metainfo.xml $(DESTDIR)$(METAINFO)
	install -m 644 $(BACKENDS) $(DESTDIR)$(libdir)/lavalamp/backends/
	install -m 644 $(VIDEO_MODULES) $(DESTDIR)$(libdir)/lavalamp/video/
	install -m 644 $(THEMES) $(DESTDIR)$(datadir)/lavalamp/themes/
	install -m 644 packaging/xscreensaver/lavalamp.xml $(DESTDIR)$(XSS_XML)
	install -m 644 packaging/lavalamp.desktop $(DESTDIR)$(APP_DIR)/lavalamp.desktop
	sed 's|@LIBEXECDIR@|$(libexecdir)|g' packaging/lavalamp-screensaver.desktop \
		>$(DESTDIR)$(APP_DIR)/screensavers/lavalamp.desktop
	chmod 644 $(DESTDIR)$(APP_DIR)/screensavers/lavalamp.desktop
	install -m 644 packaging/lavalamp.6 $(DESTDIR)$(MAN6_DIR)/lavalamp.6

uninstall:
	rm -f $(INSTALLED:%=$(DESTDIR)%)
	-rmdir $(foreach n,$(ICON_SIZES),$(DESTDIR)$(ICON_DIR)/$(n)x$(n)/apps $(DESTDIR)$(ICON_DIR)/$(n)x$(n)) \
		$(DESTDIR)$(ICON_DIR) $(DESTDIR)$(datadir)/icons $(DESTDIR)$(datadir)/metainfo \
		2>/dev/null || true
	-rmdir $(DESTDIR)$(libdir)/lavalamp/backends $(DESTDIR)$(libdir)/lavalamp/video \
		$(DESTDIR)$(libdir)/lavalamp $(DESTDIR)$(datadir)/lavalamp/themes \
		$(DESTDIR)$(datadir)/lavalamp $(DESTDIR)$(XSS_DIR) $(DESTDIR)$(dir $(XSS_XML)) \
		$(DESTDIR)$(datadir)/xscreensaver $(DESTDIR)$(APP_DIR)/screensavers \
		$(DESTDIR)$(APP_DIR) $(DESTDIR)$(MAN6_DIR) 2>/dev/null || true

# A Debian package built with dpkg-buildpackage from a clean copy of the tree
# (packaging/debian), checked by rendering a frame from the unpacked package, by lintian,
# and by a second build in another directory that must give the same bytes.
.PHONY: deb
deb:
	@sh packaging/install-deps.sh --deb
	@sh packaging/build-deb.sh $(VERSION)

clean:
	rm -rf build

# ---- Fuzzing and memcheck -----------------------------------------------------------------
# libFuzzer targets (tests/fuzz/fuzz_*.c) link the core sources they need compiled again with
# clang and the fuzz flags into build/fuzz/ (never the gcc objects). `make fuzz` runs each for
# FUZZ_SECONDS; `make fuzz-merge` minimises what they found into tests/fuzz/corpus/; `make
# memcheck` runs every backend headless under valgrind. See docs/RELIABILITY.md.
FUZZ_CC      ?= clang
FUZZ_SECONDS ?= 90
FUZZ_B       := build/fuzz
FUZZ_NAMES   := theme cli
FUZZ_RUNS    := theme theme_large cli   # theme_large: fuzz_theme on inputs up to 1 MiB
FUZZ_SAN     := -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer
FUZZ_PROGS   := $(FUZZ_NAMES:%=$(FUZZ_B)/fuzz_%)
# The regression test runs the same entry points, built with gcc like every other test.
FUZZ_GCC_OBJS := $(FUZZ_NAMES:%=$(B)/obj/tests/fuzz/fuzz_%.o)

.PHONY: fuzz fuzz-build fuzz-merge fuzz-deps memcheck
fuzz-deps:
	@sh packaging/install-deps.sh --fuzz

fuzz: fuzz-deps
	@$(MAKE) --no-print-directory fuzz-build
	@FUZZ_B=$(FUZZ_B) FUZZ_SECONDS=$(FUZZ_SECONDS) sh tests/fuzz/run.sh run $(FUZZ_RUNS)

fuzz-merge: fuzz-deps
	@$(MAKE) --no-print-directory fuzz-build
	@FUZZ_B=$(FUZZ_B) sh tests/fuzz/run.sh merge $(FUZZ_NAMES)

fuzz-build: $(FUZZ_PROGS)

$(FUZZ_B)/obj/%.o: %.c
	@mkdir -p $(@D)
	$(FUZZ_CC) $(WARN_C) -g -O1 $(FUZZ_SAN) -fsanitize=fuzzer-no-link -DLAVA_LIBFUZZER \
		$(CPPFLAGS_ALL) $(PATH_DEFS) $(TREE_DEFS) $(call pc_cflags,libconfig) -c $< -o $@

$(FUZZ_B)/fuzz_theme: $(FUZZ_B)/obj/tests/fuzz/fuzz_theme.o \
		$(patsubst %.c,$(FUZZ_B)/obj/%.o,$(wildcard src/theme*.c)) $(FUZZ_B)/obj/src/paths.o \
		$(FUZZ_B)/obj/src/files.o
	$(FUZZ_CC) $(FUZZ_SAN) -fsanitize=fuzzer $^ -o $@ $(call pc_libs,libconfig) -ldl -lm

$(FUZZ_B)/fuzz_cli: $(FUZZ_B)/obj/tests/fuzz/fuzz_cli.o $(FUZZ_B)/obj/src/cli.o
	$(FUZZ_CC) $(FUZZ_SAN) -fsanitize=fuzzer $^ -o $@ -lm

$(B)/tests/test_fuzz_regressions: $(B)/obj/tests/test_fuzz_regressions.o $(FUZZ_GCC_OBJS) \
		$(CORE_LIB) $(SAN_KEEP)
	@mkdir -p $(@D)
	$(CC) $(SAN_FLAGS) $(LDFLAGS) -rdynamic $^ -o $@ $(call pc_libs,cmocka) $(CORE_LIBS)

# The bench's statistics, held to known distributions.
$(B)/tests/test_bench_stats: $(B)/obj/tests/test_bench_stats.o $(B)/obj/bench/stats.o $(CORE_LIB) \
		$(SAN_KEEP)
	@mkdir -p $(@D)
	$(CC) $(SAN_FLAGS) $(LDFLAGS) -rdynamic $^ -o $@ $(call pc_libs,cmocka) $(CORE_LIBS)

# The bench's scene (bench/scene.c) is what test_session compares with the program's frame.
$(B)/tests/test_session: $(B)/obj/tests/test_session.o $(B)/obj/bench/scene.o $(CORE_LIB) \
		$(SAN_KEEP)
	@mkdir -p $(@D)
	$(CC) $(SAN_FLAGS) $(LDFLAGS) -rdynamic $^ -o $@ $(call pc_libs,cmocka) $(CORE_LIBS)

# valgrind and ASan do not mix: memcheck always runs the plain gcc build in build/. `make
# test` runs the same script (tests/memcheck.sh); this target runs it alone.
memcheck: deps
	@$(MAKE) --no-print-directory SANITIZE= BUILD=build all
	@BUILD=build MEMCHECK_FRAMES=$(MEMCHECK_FRAMES) sh tests/memcheck.sh

# `make soak`: every backend headless at a high time scale for SOAK_SECONDS of wall time in
# all, one after the other: --stats invariants, resident memory and frame time must hold
# (tests/soak/run.sh). Too long for `make test`; CI runs a short one.
SOAK_SECONDS ?= 600
.PHONY: soak
soak: deps
	@$(MAKE) --no-print-directory all
	@BUILD=$(B) SOAK_SECONDS=$(SOAK_SECONDS) sh tests/soak/run.sh

# Keep every intermediate object, so tests are not recompiled on each run.
.SECONDARY:

-include $(shell find $(B) -name '*.d' 2>/dev/null)
