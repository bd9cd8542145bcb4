// The build hash slot: zero as compiled, the digest of the flash image written into the ELF after
// the link (firmware/scripts/build_hash.py), so the board can report which image it runs.
#include <avr/pgmspace.h>

#include "board.h"

extern "C" {
// used: nothing in C++ reads it directly, only through pgm_read_dword below
extern const uint32_t qh_build_hash PROGMEM;
const uint32_t qh_build_hash PROGMEM __attribute__((used)) = 0;
}

uint32_t AvrBoard::build_hash() { return pgm_read_dword(&qh_build_hash); }
