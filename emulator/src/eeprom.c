/*
 * EEPROM persistence: the file is loaded over the ELF's .eeprom contents at open and rewritten
 * once the firmware has stopped writing (no write to EECR for QE_EEPROM_QUIET_US: a save,
 * 3.4 ms per byte, is one burst), and at close. The new file is a unique temporary, synced,
 * then renamed over the old one: a kill at any point leaves the old file or the new one.
 * simavr itself only keeps the EEPROM in memory.
 */
#include <errno.h>
#include <fcntl.h>
#include <libgen.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <avr_eeprom.h>
#include <sim_time.h>

#include "qe_internal.h"

#define QE_EECR 0x3f             /* data address; every EEPROM write goes through EEMPE/EEPE here */
#define QE_EEPROM_QUIET_US 20000 /* > 3.4 ms a byte: a save in progress is never this quiet */

static uint8_t *live(const qe_t *e) {
  avr_eeprom_desc_t d = {.ee = NULL, .offset = 0, .size = 0};
  avr_ioctl(e->avr, AVR_IOCTL_EEPROM_GET, &d); /* ee NULL: returns the live buffer */
  return d.ee;
}

static void eecr_cb(avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)value;
  qe_t *e = param;
  e->eeprom_dirty = 1;
  e->eeprom_written = e->avr->cycle;
}

/* The rename made durable: the directory's entry synced too. */
static void sync_dir(const char *path) {
  char copy[strlen(path) + 1];
  memcpy(copy, path, sizeof copy);
  int fd = open(dirname(copy), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    fsync(fd);
    close(fd);
  }
}

static int save(qe_t *e) {
  char tmp[strlen(e->eeprom_path) + 16];
  snprintf(tmp, sizeof tmp, "%s.tmp-XXXXXX", e->eeprom_path);
  int fd = mkstemp(tmp);
  if (fd < 0) {
    qe_set_error(e, "cannot write EEPROM file %s: %s", tmp, strerror(errno));
    return -1;
  }
  mode_t mask = umask(0);
  umask(mask);
  const uint8_t *p = live(e);
  size_t left = e->eeprom_size;
  int ok = !fchmod(fd, 0666 & ~mask);
  while (ok && left) {
    ssize_t n = write(fd, p, left);
    ok = n > 0 || (n < 0 && errno == EINTR);
    if (n > 0) {
      p += n;
      left -= (size_t)n;
    }
  }
  if (!ok || fsync(fd)) {
    qe_set_error(e, "cannot write EEPROM file %s: %s", tmp, strerror(errno));
    close(fd);
    unlink(tmp);
    return -1;
  }
  close(fd);
  if (rename(tmp, e->eeprom_path)) {
    qe_set_error(e, "cannot replace EEPROM file %s: %s", e->eeprom_path, strerror(errno));
    unlink(tmp);
    return -1;
  }
  sync_dir(e->eeprom_path);
  memcpy(e->eeprom_saved, live(e), e->eeprom_size);
  return 0;
}

int qe_eeprom_init(qe_t *e, const char *path) {
  e->eeprom_size = e->avr->e2end + 1;
  if (!path) return 0;
  FILE *f = fopen(path, "rb");
  if (f) {
    /* the file's size from fstat, not from reading: a read stops one byte past the
     * EEPROM's size, so a larger file would be reported as size + 1 bytes */
    struct stat st;
    int is_file = !fstat(fileno(f), &st) && S_ISREG(st.st_mode);
    size_t n =
        is_file && (size_t)st.st_size == e->eeprom_size ? fread(live(e), 1, e->eeprom_size, f) : 0;
    fclose(f);
    if (!is_file) {
      qe_set_error(e, "EEPROM file %s is not a regular file", path);
      return -1;
    }
    if (n != e->eeprom_size) {
      qe_set_error(e, "EEPROM file %s holds %lld bytes; the atmega2560 has %zu", path,
                   (long long)st.st_size, e->eeprom_size);
      return -1;
    }
  } else if (errno != ENOENT) {
    qe_set_error(e, "cannot read EEPROM file %s: %s", path, strerror(errno));
    return -1;
  }
  /* only now: a half-opened emulator must never overwrite the file at close */
  e->eeprom_path = strdup(path);
  e->eeprom_saved = malloc(e->eeprom_size);
  memcpy(e->eeprom_saved, live(e), e->eeprom_size);
  avr_irq_register_notify(avr_iomem_getirq(e->avr, QE_EECR, NULL, AVR_IOMEM_IRQ_ALL), eecr_cb, e);
  return 0; /* a missing file is written by the first save: reading a board creates nothing */
}

int qe_eeprom_sync(qe_t *e) {
  if (!e->eeprom_dirty ||
      e->avr->cycle - e->eeprom_written < avr_usec_to_cycles(e->avr, QE_EEPROM_QUIET_US))
    return 0;
  e->eeprom_dirty = 0;
  if (!memcmp(e->eeprom_saved, live(e), e->eeprom_size)) return 0;
  return save(e);
}

int qe_eeprom_flush(qe_t *e) {
  e->eeprom_dirty = 0;
  if (!e->eeprom_path || !memcmp(e->eeprom_saved, live(e), e->eeprom_size)) return QE_OK;
  return save(e) ? QE_ERROR : QE_OK;
}

void qe_eeprom_free(qe_t *e) {
  if (e->eeprom_path && e->eeprom_saved && memcmp(e->eeprom_saved, live(e), e->eeprom_size))
    save(e);
  free(e->eeprom_path);
  free(e->eeprom_saved);
}

size_t qe_eeprom(const qe_t *e, uint8_t *buf, size_t cap) {
  memcpy(buf, live(e), cap < e->eeprom_size ? cap : e->eeprom_size);
  return e->eeprom_size;
}
