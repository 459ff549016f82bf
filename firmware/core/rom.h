/* Read-only tables: in flash on the AVR (PROGMEM, read with memcpy_P), plain const elsewhere.
 * The one place the core knows about Harvard memory; everything else reads through rom_copy(). */
#pragma once
#include <string.h>
#ifdef __AVR__
#include <avr/pgmspace.h>
#define MH_ROM PROGMEM
static inline void rom_copy(void *dst, const void *src, size_t n) { memcpy_P(dst, src, n); }
#else
#define MH_ROM
static inline void rom_copy(void *dst, const void *src, size_t n) { memcpy(dst, src, n); }
#endif
