/*
 * The board as its fuses make it: the bootloader's Intel hex in the boot section, and BOOTRST
 * pointing the reset vector there, so every reset (and every port open, see bridge.c) enters the
 * bootloader, which starts the application by jumping to 0. Also a copy of the flash, to check
 * what the bootloader's self-programming wrote.
 */
#include <stdio.h>
#include <string.h>

#include "qe_internal.h"

/* The ATmega2560's four BOOTSZ choices: 512, 1024, 2048, 4096 words below the end of flash. */
static int is_boot_section(uint32_t base, uint32_t flash_bytes) {
  for (uint32_t words = 512; words <= 4096; words *= 2)
    if (base == flash_bytes - 2 * words) return 1;
  return 0;
}

static int hex_byte(const char *s) {
  unsigned v;
  return sscanf(s, "%2x", &v) == 1 ? (int)v : -1;
}

/* Intel hex records 00 (data), 01 (end), 02 and 04 (segment and linear bases); the start
 * address records 03 and 05 mean nothing to a core that starts at its reset vector. simavr's own
 * reader prints a complaint about 03 on stdout, where quadhil emu prints its endpoints.
 * Returns the lowest address written, or -1. */
static int64_t load_hex(qe_t *e, const char *path) {
  FILE *f = fopen(path, "r");
  if (!f) {
    qe_set_error(e, "cannot open the bootloader %s", path);
    return -1;
  }
  uint32_t size = e->avr->flashend + 1, base = 0;
  int64_t low = -1;
  char line[600];
  int n = 0, bad = 0, end = 0;
  while (!end && !bad && fgets(line, sizeof line, f)) {
    n++;
    uint8_t rec[260];
    size_t len = strcspn(line, "\r\n");
    if (!len) continue;
    int count = line[0] == ':' && len >= 11 && len % 2 == 1 ? hex_byte(line + 1) : -1;
    bad = count < 0 || len != 11 + 2 * (size_t)count;
    uint8_t sum = 0;
    for (int i = 0; !bad && i < count + 5; i++) {
      int b = hex_byte(line + 1 + 2 * i);
      bad = b < 0;
      sum += rec[i] = b;
    }
    if (bad || sum) {
      bad = 1;
      break;
    }
    uint32_t addr = base + (rec[1] << 8 | rec[2]);
    switch (rec[3]) {
      case 0:
        bad = addr + count > size;
        if (!bad) {
          memcpy(e->avr->flash + addr, rec + 4, count);
          if (low < 0 || addr < low) low = addr;
        }
        break;
      case 1:
        end = 1;
        break;
      case 2:
        base = (rec[4] << 8 | rec[5]) << 4;
        break;
      case 4:
        base = (uint32_t)(rec[4] << 8 | rec[5]) << 16;
        break;
    }
  }
  fclose(f);
  if (bad || low < 0) {
    qe_set_error(e, "%s: line %d is not an Intel hex record of the %u KB flash", path, n,
                 size / 1024);
    return -1;
  }
  return low;
}

int qe_boot_init(qe_t *e, const char *hex_path) {
  avr_t *avr = e->avr;
  uint32_t flash_bytes = avr->flashend + 1;
  int64_t base = load_hex(e, hex_path);
  if (base < 0) return -1;
  if (!is_boot_section(base, flash_bytes)) {
    qe_set_error(e, "%s starts at 0x%05x, not at a boot section of the %u KB flash", hex_path,
                 (unsigned)base, flash_bytes / 1024);
    return -1;
  }
  avr->reset_pc = avr->pc = e->boot_pc = base;
  /* the application may be rewritten anywhere below the boot section */
  avr->codeend = avr->flashend;
  return 0;
}

size_t qe_flash(const qe_t *e, uint8_t *buf, size_t cap) {
  size_t size = e->avr->flashend + 1;
  memcpy(buf, e->avr->flash, cap < size ? cap : size);
  return size;
}
