# Builds the simavr bridge and its test firmware into $(BUILD)/tools/.
#   make            bridge + test firmware
#   make BUILD=dir  somewhere else (default: the repository's build/)
ROOT   := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/../..)
BUILD  ?= $(ROOT)/build
override BUILD := $(abspath $(BUILD))
OUT    := $(BUILD)/tools
CC     ?= cc
CFLAGS ?= -O2 -g -Wall -Wextra
SIMAVR := $(shell pkg-config --cflags --libs simavr) -lelf
AVRCC  := avr-gcc
AVRFLAGS := -mmcu=atmega2560 -DF_CPU=16000000UL -Os -g -Wall -std=gnu99

BRIDGE := $(OUT)/simavr_bridge
TESTFW := $(OUT)/testfw_echo.elf $(OUT)/testfw_rxstamp.elf $(OUT)/testfw_notick.elf $(OUT)/testfw_wake.elf $(OUT)/testfw_pins.elf \
          $(OUT)/testfw_irqoff.elf

all: $(BRIDGE) $(TESTFW)

$(BRIDGE): simavr_bridge.c pins.c pins.h | $(OUT)
	$(CC) $(CFLAGS) -o $@ simavr_bridge.c pins.c $(SIMAVR)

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
	rm -f $(BRIDGE) $(TESTFW)

.PHONY: all clean
