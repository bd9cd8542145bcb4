/*
 * Firmware checks before simavr sees the file: simavr loads any ELF into any core without a word,
 * so a wrong file would run as garbage. Also finds the heartbeat counter in the symbol table.
 */
#include <errno.h>
#include <fcntl.h>
#include <gelf.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "qe_internal.h"

#ifndef EM_AVR
#define EM_AVR 83
#endif
#define QE_AVR_MACH_MASK 0x7f   /* e_flags: avr-gcc's architecture number */
#define QE_AVR6 6               /* 256 KB flash, 3-byte PC: the ATmega2560's architecture */
#define QE_DATA_OFFSET 0x800000 /* avr-ld puts data space at this virtual address */

/* avr-libc's .note.gnu.avr.deviceinfo: six u32 memory fields, a u32 offset-table length
 * (counting itself), the offsets, then a string table; offset 0 of the table names the device. */
static const char *device_name(Elf_Data *d) {
  const uint8_t *p = d->d_buf;
  size_t n = d->d_size;
  GElf_Nhdr nh;
  size_t name_off, desc_off;
  if (!gelf_getnote(d, 0, &nh, &name_off, &desc_off) || nh.n_descsz < 32 ||
      desc_off + nh.n_descsz > n)
    return NULL;
  const uint8_t *desc = p + desc_off;
  uint32_t table_len, name;
  memcpy(&table_len, desc + 24, 4);
  memcpy(&name, desc + 28, 4);
  size_t at = 24 + (size_t)table_len + name;
  if (at >= nh.n_descsz || !memchr(desc + at, 0, nh.n_descsz - at)) return NULL;
  return (const char *)desc + at;
}

/* A file cut short (a copy interrupted, a download ended early) reads as an ELF whose tables
 * and segments point past its end: named as such, not run as a core that crashes at PC 0. */
static int truncated(Elf *elf, const GElf_Ehdr *eh, int fd, const char *path, char *err,
                     size_t errlen) {
  struct stat st;
  if (fstat(fd, &st)) return 0;
  uint64_t size = (uint64_t)st.st_size;
  uint64_t need = eh->e_shoff + (uint64_t)eh->e_shnum * eh->e_shentsize;
  uint64_t ph = eh->e_phoff + (uint64_t)eh->e_phnum * eh->e_phentsize;
  if (ph > need) need = ph;
  size_t n = 0;
  elf_getphdrnum(elf, &n);
  for (size_t i = 0; i < n && need <= size; i++) {
    GElf_Phdr p;
    if (gelf_getphdr(elf, (int)i, &p) && p.p_offset + p.p_filesz > need)
      need = p.p_offset + p.p_filesz;
  }
  if (need <= size) return 0;
  snprintf(err, errlen, "%s is truncated: %llu bytes, its ELF headers describe %llu", path,
           (unsigned long long)size, (unsigned long long)need);
  return 1;
}

int qe_elf_check(const char *path, const char *hb_symbol, int32_t *hb_addr, char *err,
                 size_t errlen) {
  *hb_addr = -1;
  int fd = open(path, O_RDONLY);
  if (fd < 0) {
    snprintf(err, errlen, "cannot open firmware %s: %s", path, strerror(errno));
    return -1;
  }
  elf_version(EV_CURRENT);
  Elf *elf = elf_begin(fd, ELF_C_READ, NULL);
  GElf_Ehdr eh;
  int rc = -1;
  if (!elf || elf_kind(elf) != ELF_K_ELF || !gelf_getehdr(elf, &eh)) {
    char magic[SELFMAG];
    if (pread(fd, magic, SELFMAG, 0) == SELFMAG && !memcmp(magic, ELFMAG, SELFMAG))
      snprintf(err, errlen, "%s is truncated: its ELF header is cut short", path);
    else
      snprintf(err, errlen, "%s is not an ELF file", path);
    goto out;
  }
  if (eh.e_machine != EM_AVR) {
    snprintf(err, errlen, "%s is not AVR firmware (ELF machine %d; AVR is %d)", path, eh.e_machine,
             EM_AVR);
    goto out;
  }
  if (truncated(elf, &eh, fd, path, err, errlen)) goto out;
  size_t shstrndx;
  elf_getshdrstrndx(elf, &shstrndx);
  const char *device = NULL;
  GElf_Sym hb = {.st_size = 0};
  int have_hb = 0;
  Elf_Scn *scn = NULL;
  while ((scn = elf_nextscn(elf, scn))) {
    GElf_Shdr sh;
    gelf_getshdr(scn, &sh);
    const char *name = elf_strptr(elf, shstrndx, sh.sh_name);
    Elf_Data *d = elf_getdata(scn, NULL);
    if (!d) continue;
    if (name && !strcmp(name, ".note.gnu.avr.deviceinfo")) {
      device = device_name(d);
    } else if (sh.sh_type == SHT_SYMTAB && hb_symbol) {
      for (size_t i = 0; i < sh.sh_size / sh.sh_entsize; i++) {
        GElf_Sym sym;
        gelf_getsym(d, i, &sym);
        const char *sn = elf_strptr(elf, sh.sh_link, sym.st_name);
        if (sn && !strcmp(sn, hb_symbol)) {
          hb = sym;
          have_hb = 1;
        }
      }
    }
  }
  if (device && strcmp(device, "atmega2560")) {
    snprintf(err, errlen, "%s is built for %s; the board is an atmega2560", path, device);
    goto out;
  }
  if (!device && (eh.e_flags & QE_AVR_MACH_MASK) != QE_AVR6) {
    snprintf(err, errlen, "%s is built for AVR architecture avr%u; the atmega2560 is avr6", path,
             eh.e_flags & QE_AVR_MACH_MASK);
    goto out;
  }
  if (have_hb) {
    if (hb.st_size != 4 || hb.st_value < QE_DATA_OFFSET + 0x200 ||
        hb.st_value >= QE_DATA_OFFSET + 0x2200) {
      snprintf(err, errlen, "%s: %s must be a uint32_t in RAM", path, hb_symbol);
      goto out;
    }
    *hb_addr = hb.st_value - QE_DATA_OFFSET;
  }
  rc = 0;
out:
  if (elf) elf_end(elf);
  close(fd);
  return rc;
}
