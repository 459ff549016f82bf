/* Read-only tables: in flash on the AVR (PROGMEM, read with memcpy_P), plain const elsewhere.
 * The one place the core knows about Harvard memory; everything else reads through rom_copy()
 * or, for tables that may sit above the first 64 KB of flash (MH_ROM_FAR), rom_far_u32(). */
#pragma once
#include <stdint.h>
#include <string.h>
#ifdef __AVR__
#include <avr/pgmspace.h>
#define MH_ROM PROGMEM
/* placed with the code (after it), not among .progmem: keeps the near tables below 64 KB */
#define MH_ROM_FAR __attribute__((section(".text.mh_rom_far")))
typedef uint32_t rom_far_t;
#define rom_far_addr(table) ((rom_far_t)pgm_get_far_address(table))
static inline void rom_copy(void *dst, const void *src, size_t n) { memcpy_P(dst, src, n); }
static inline uint32_t rom_far_u32(rom_far_t addr) { return pgm_read_dword_far(addr); }
#else
#define MH_ROM
#define MH_ROM_FAR
typedef uintptr_t rom_far_t;
#define rom_far_addr(table) ((rom_far_t)(table))
static inline void rom_copy(void *dst, const void *src, size_t n) { memcpy(dst, src, n); }
static inline uint32_t rom_far_u32(rom_far_t addr)
{
    uint32_t v;
    memcpy(&v, reinterpret_cast<const void *>(addr), sizeof v);
    return v;
}
#endif
