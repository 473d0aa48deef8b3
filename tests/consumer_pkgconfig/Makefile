# A separate project that knows libfacemuscle only through pkg-config (set PKG_CONFIG_PATH to
# <prefix>/lib/pkgconfig for an install outside the standard places). It builds the same
# program as tests/consumer twice: against the shared library, and fully static.
#   make -C tests/consumer_pkgconfig OUT=/some/folder
OUT ?= .
SOURCE := $(dir $(lastword $(MAKEFILE_LIST)))../consumer/main.c
CC ?= cc

all: $(OUT)/pc_shared $(OUT)/pc_static

$(OUT)/pc_shared: $(SOURCE)
	$(CC) $(CFLAGS) $< $$(pkg-config --cflags --libs facemuscle) -o $@

$(OUT)/pc_static: $(SOURCE)
	$(CC) $(CFLAGS) -static $< $$(pkg-config --static --cflags --libs facemuscle) -o $@

.PHONY: all
