/*
 * EEPROM persistence: the file is loaded over the ELF's .eeprom contents at open, rewritten
 * (atomically, by rename) after a step in which the firmware touched EECR and changed a byte,
 * and at close. simavr itself only keeps the EEPROM in memory.
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <avr_eeprom.h>

#include "qe_internal.h"

#define QE_EECR 0x3f	/* data address; every EEPROM write goes through EEMPE/EEPE here */

static uint8_t *live(const qe_t *e)
{
	avr_eeprom_desc_t d = { .ee = NULL, .offset = 0, .size = 0 };
	avr_ioctl(e->avr, AVR_IOCTL_EEPROM_GET, &d);	/* ee NULL: returns the live buffer */
	return d.ee;
}

static void eecr_cb(avr_irq_t *irq, uint32_t value, void *param)
{
	(void)irq; (void)value;
	((qe_t *)param)->eeprom_dirty = 1;
}

static int save(qe_t *e)
{
	char tmp[strlen(e->eeprom_path) + 8];
	snprintf(tmp, sizeof tmp, "%s.tmp", e->eeprom_path);
	FILE *f = fopen(tmp, "wb");
	if (!f || fwrite(live(e), 1, e->eeprom_size, f) != e->eeprom_size || fflush(f) ||
			fsync(fileno(f))) {
		qe_set_error(e, "cannot write EEPROM file %s: %s", tmp, strerror(errno));
		if (f)
			fclose(f);
		return -1;
	}
	fclose(f);
	if (rename(tmp, e->eeprom_path)) {
		qe_set_error(e, "cannot replace EEPROM file %s: %s", e->eeprom_path,
				strerror(errno));
		return -1;
	}
	memcpy(e->eeprom_saved, live(e), e->eeprom_size);
	return 0;
}

int qe_eeprom_init(qe_t *e, const char *path)
{
	e->eeprom_size = e->avr->e2end + 1;
	if (!path)
		return 0;
	FILE *f = fopen(path, "rb");
	if (f) {
		/* the file's size from fstat, not from reading: a read stops one byte past the
		 * EEPROM's size, so a larger file would be reported as size + 1 bytes */
		struct stat st;
		int is_file = !fstat(fileno(f), &st) && S_ISREG(st.st_mode);
		size_t n = is_file && (size_t)st.st_size == e->eeprom_size ?
			fread(live(e), 1, e->eeprom_size, f) : 0;
		fclose(f);
		if (!is_file) {
			qe_set_error(e, "EEPROM file %s is not a regular file", path);
			return -1;
		}
		if (n != e->eeprom_size) {
			qe_set_error(e, "EEPROM file %s holds %lld bytes; the atmega2560 has %zu",
					path, (long long)st.st_size, e->eeprom_size);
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
	avr_irq_register_notify(avr_iomem_getirq(e->avr, QE_EECR, NULL, AVR_IOMEM_IRQ_ALL),
			eecr_cb, e);
	return f ? 0 : save(e);
}

int qe_eeprom_sync(qe_t *e)
{
	if (!e->eeprom_dirty)
		return 0;
	e->eeprom_dirty = 0;
	if (!memcmp(e->eeprom_saved, live(e), e->eeprom_size))
		return 0;
	return save(e);
}

void qe_eeprom_free(qe_t *e)
{
	if (e->eeprom_path && e->eeprom_saved && memcmp(e->eeprom_saved, live(e), e->eeprom_size))
		save(e);
	free(e->eeprom_path);
	free(e->eeprom_saved);
}

size_t qe_eeprom(const qe_t *e, uint8_t *buf, size_t cap)
{
	memcpy(buf, live(e), cap < e->eeprom_size ? cap : e->eeprom_size);
	return e->eeprom_size;
}
