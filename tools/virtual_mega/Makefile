# Builds the virtual Arduino Mega 2560 into $(BUILD)/tools/.
#   make            the board
#   make BUILD=dir  somewhere else (default: the repository's build/)
#   make SIMAVR_LIB=debian  link Debian's libsimavr even when simavr was built from source (../simavr.mk)
ROOT   := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/../..)
BUILD  ?= $(ROOT)/build
override BUILD := $(abspath $(BUILD))
OUT    := $(BUILD)/tools
CC     ?= cc
CFLAGS ?= -O2 -g -Wall -Wextra
include $(ROOT)/tools/simavr.mk
# the stock Mega 2560 bootloader shipped by Debian's arduino-core-avr
BOOTLOADER ?= $(shell dpkg -L arduino-core-avr 2>/dev/null | grep 'stk500v2/stk500boot_v2_mega2560.hex$$' | head -1)

AVRCC  := avr-gcc
AVRFLAGS := -mmcu=atmega2560 -DF_CPU=16000000UL -Os -g -Wall -std=gnu99

BOARD := $(OUT)/virtual_mega
TESTFW := $(OUT)/testfw_slow_reader.hex $(OUT)/testfw_tx_stamp.hex $(OUT)/testfw_rxstamp.hex

all: $(BOARD) $(TESTFW)

$(BOARD): virtual_mega.c port_speed.c $(SIMAVR_DEPS) $(SIMAVR_STAMP) | $(OUT)
	$(CC) $(CFLAGS) $(SIMAVR_OPT) -DDEFAULT_BOOTLOADER='"$(BOOTLOADER)"' -DSIMAVR_LIB='"$(SIMAVR_DESC)"' \
	  -o $@ virtual_mega.c port_speed.c $(SIMAVR_LINK) -lm

$(OUT)/testfw_%.hex: testfw/%.c testfw/uart0.h | $(OUT)
	$(AVRCC) $(AVRFLAGS) -o $(@:.hex=.elf) $<
	avr-objcopy -O ihex -R .eeprom $(@:.hex=.elf) $@

# the bridge's echo firmware stamping each received byte with TCNT1, as a HEX for the flash image
$(OUT)/testfw_rxstamp.hex: ../simavr_bridge/testfw/echo.c | $(OUT)
	$(AVRCC) $(AVRFLAGS) -DRX_STAMP -o $(@:.hex=.vm.elf) $<
	avr-objcopy -O ihex -R .eeprom $(@:.hex=.vm.elf) $@

$(OUT):
	mkdir -p $@

clean:
	rm -f $(BOARD) $(SIMAVR_STAMP) $(TESTFW) $(OUT)/testfw_slow_reader.elf $(OUT)/testfw_tx_stamp.elf $(OUT)/testfw_rxstamp.vm.elf

.PHONY: all clean
