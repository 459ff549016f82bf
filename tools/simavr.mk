# Which libsimavr the bridge and the virtual Mega link; included by their Makefiles (BUILD set first).
#   own     simavr built from Debian's source package with -O3 and LTO by tools/build_simavr.sh
#           (BUILD/simavr/libsimavr.a, static; the default when it is built)
#   debian  Debian's shared libsimavr (the fallback, or forced with SIMAVR_LIB=debian)
# Each binary's --version says which one it linked.
SIMAVR_OWN_DIR := $(BUILD)/simavr
SIMAVR_OWN_A   := $(SIMAVR_OWN_DIR)/libsimavr.a
SIMAVR_LIB     ?= $(if $(wildcard $(SIMAVR_OWN_A)),own,debian)
SIMAVR_DEBIAN_LINK := $(shell pkg-config --cflags --libs simavr) -lelf
SIMAVR_DEBIAN_DESC := $(shell dpkg-query -W -f='$${source:Version}' libsimavr2 2>/dev/null) from the Debian package (shared)
ifeq ($(SIMAVR_LIB),own)
 # -O3 -flto here too: the link step compiles the library and the caller together (LTO inlines across them)
 SIMAVR_OPT  := -O3 -flto=auto
 SIMAVR_LINK := -I$(SIMAVR_OWN_DIR)/include $(SIMAVR_OWN_A) -lelf
 SIMAVR_DEPS := $(SIMAVR_OWN_A)
 SIMAVR_DESC := $(shell cat $(SIMAVR_OWN_DIR)/libsimavr.desc 2>/dev/null)
else ifeq ($(SIMAVR_LIB),debian)
 SIMAVR_OPT  :=
 SIMAVR_LINK := $(SIMAVR_DEBIAN_LINK)
 SIMAVR_DEPS :=
 SIMAVR_DESC := $(SIMAVR_DEBIAN_DESC)
else
 $(error SIMAVR_LIB must be own or debian, not $(SIMAVR_LIB))
endif
# a binary is relinked when the choice changes (the stamp's text changes only then)
SIMAVR_STAMP := $(OUT)/.simavr_lib.$(notdir $(CURDIR))
$(shell mkdir -p $(OUT) && { echo '$(SIMAVR_LIB) $(SIMAVR_DESC)' | cmp -s - $(SIMAVR_STAMP) || echo '$(SIMAVR_LIB) $(SIMAVR_DESC)' > $(SIMAVR_STAMP); })
