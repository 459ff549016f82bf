# Builds the simavr bridge and its test firmware into $(BUILD)/tools/.
#   make                    bridge + test firmware
#   make BUILD=dir          somewhere else (default: the repository's build/)
#   make SIMAVR_LIB=debian  link Debian's libsimavr even when simavr was built from source (../simavr.mk)
# With simavr built from source the bridge links it (-O3, LTO) and simavr_bridge-debian, the same
# bridge on Debian's libsimavr, is built too (tests/tools/test_bridge_simavr_build.py compares them).
ROOT   := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/../..)
BUILD  ?= $(ROOT)/build
override BUILD := $(abspath $(BUILD))
OUT    := $(BUILD)/tools
CC     ?= cc
CFLAGS ?= -O2 -g -Wall -Wextra
include $(ROOT)/tools/simavr.mk
AVRCC  := avr-gcc
AVRFLAGS := -mmcu=atmega2560 -DF_CPU=16000000UL -Os -g -Wall -std=gnu99

BRIDGE := $(OUT)/simavr_bridge
BRIDGE_DEBIAN := $(if $(filter own,$(SIMAVR_LIB)),$(OUT)/simavr_bridge-debian)
TESTFW := $(OUT)/testfw_echo.elf $(OUT)/testfw_rxstamp.elf $(OUT)/testfw_notick.elf $(OUT)/testfw_wake.elf $(OUT)/testfw_pins.elf \
          $(OUT)/testfw_irqoff.elf

all: $(BRIDGE) $(BRIDGE_DEBIAN) $(TESTFW)

$(BRIDGE): simavr_bridge.c pins.c pins.h $(SIMAVR_DEPS) $(SIMAVR_STAMP) | $(OUT)
	$(CC) $(CFLAGS) $(SIMAVR_OPT) -DSIMAVR_LIB='"$(SIMAVR_DESC)"' -o $@ simavr_bridge.c pins.c $(SIMAVR_LINK)

$(OUT)/simavr_bridge-debian: simavr_bridge.c pins.c pins.h | $(OUT)
	$(CC) $(CFLAGS) -DSIMAVR_LIB='"$(SIMAVR_DEBIAN_DESC)"' -o $@ simavr_bridge.c pins.c $(SIMAVR_DEBIAN_LINK)

$(OUT)/testfw_echo.elf: testfw/echo.c | $(OUT)
	$(AVRCC) $(AVRFLAGS) -o $@ $<

$(OUT)/testfw_notick.elf: testfw/echo.c | $(OUT)
	$(AVRCC) $(AVRFLAGS) -DTICK_MS=0 -o $@ $<

$(OUT)/testfw_rxstamp.elf: testfw/echo.c | $(OUT)
	$(AVRCC) $(AVRFLAGS) -DRX_STAMP -o $@ $<

$(OUT)/testfw_wake.elf: testfw/echo.c | $(OUT)
	$(AVRCC) $(AVRFLAGS) -DRX_STAMP -DWAKE_PERIOD=48 -o $@ $<

$(OUT)/testfw_pins.elf: testfw/pins.c | $(OUT)
	$(AVRCC) $(AVRFLAGS) -o $@ $<

$(OUT)/testfw_irqoff.elf: testfw/irqoff.c | $(OUT)
	$(AVRCC) $(AVRFLAGS) -o $@ $<

$(OUT):
	mkdir -p $@

clean:
	rm -f $(BRIDGE) $(OUT)/simavr_bridge-debian $(SIMAVR_STAMP) $(TESTFW)

.PHONY: all clean
