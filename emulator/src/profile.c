/*
 * Cycle profiler: charges every executed cycle to the firmware function it ran in, from the ELF's
 * symbol table, and to the flash word it ran at (the host maps words to source lines). Enabled,
 * the lockstep loop runs instructions through profiled_run() below, simavr 1.6's run step with
 * counters; disabled, the loop runs its plain step (core.c) and nothing here runs.
 */
#include <fcntl.h>
#include <gelf.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "qe_internal.h"

#include <sim_core.h>

#define QE_VECTORS 57          /* the ATmega2560's interrupt vectors, 4 bytes each */
#define QE_TEXT_LIMIT 0x800000 /* avr-ld's data space starts here */

struct qe_profile {
  int on;
  uint32_t n; /* rows: the functions, then the unattributed row */
  qe_profile_fn_t *fn;
  qe_profile_count_t *count;
  uint32_t words;
  uint32_t *word_fn;     /* row of every flash word */
  uint64_t *word_cycles; /* cycles charged at every flash word */
};

typedef struct {
  GElf_Sym sym;
  const char *name;
} sym_t;

/* Among symbols at one address the row is named after a sized function, then a global name,
 * then the first name alphabetically: a deterministic choice. */
static int sym_rank(const sym_t *s) {
  return (s->sym.st_size ? 0 : 4) + (GELF_ST_TYPE(s->sym.st_info) == STT_FUNC ? 0 : 2) +
         (GELF_ST_BIND(s->sym.st_info) == STB_GLOBAL ? 0 : 1);
}

static int sym_cmp(const void *a, const void *b) {
  const sym_t *x = a, *y = b;
  if (x->sym.st_value != y->sym.st_value) return x->sym.st_value < y->sym.st_value ? -1 : 1;
  if (sym_rank(x) != sym_rank(y)) return sym_rank(x) - sym_rank(y);
  return strcmp(x->name, y->name);
}

static int wanted(Elf *elf, const GElf_Sym *s, const char *name) {
  int type = GELF_ST_TYPE(s->st_info);
  if (!name || !*name || (type != STT_FUNC && type != STT_NOTYPE) || s->st_shndx == SHN_UNDEF ||
      s->st_shndx >= SHN_LORESERVE || s->st_value >= QE_TEXT_LIMIT)
    return 0;
  GElf_Shdr sh;
  Elf_Scn *scn = elf_getscn(elf, s->st_shndx);
  return scn && gelf_getshdr(scn, &sh) && (sh.sh_flags & SHF_EXECINSTR);
}

/* The code symbols of the ELF, sorted by address, one per address. */
static sym_t *read_symbols(qe_t *e, Elf *elf, size_t *count) {
  sym_t *syms = NULL;
  size_t n = 0;
  Elf_Scn *scn = NULL;
  while ((scn = elf_nextscn(elf, scn))) {
    GElf_Shdr sh;
    Elf_Data *d;
    if (!gelf_getshdr(scn, &sh) || sh.sh_type != SHT_SYMTAB || !(d = elf_getdata(scn, NULL)))
      continue;
    size_t total = sh.sh_size / sh.sh_entsize;
    syms = realloc(syms, (n + total) * sizeof *syms);
    for (size_t i = 0; i < total; i++) {
      GElf_Sym s;
      gelf_getsym(d, i, &s);
      const char *name = elf_strptr(elf, sh.sh_link, s.st_name);
      if (wanted(elf, &s, name)) syms[n++] = (sym_t){s, name};
    }
  }
  if (!n) {
    qe_set_error(e, "%s has no code symbols to profile by (stripped?)", e->elf_path);
    free(syms);
    return NULL;
  }
  qsort(syms, n, sizeof *syms, sym_cmp);
  size_t kept = 0;
  for (size_t i = 0; i < n; i++)
    if (!kept || syms[i].sym.st_value != syms[kept - 1].sym.st_value) syms[kept++] = syms[i];
  *count = kept;
  return syms;
}

static void own(qe_profile_t *p, uint32_t row, uint64_t from, uint64_t to) {
  for (uint64_t w = from / 2; w < to / 2 && w < p->words; w++) p->word_fn[w] = row;
}

static inline uint32_t row_at(const qe_profile_t *p, avr_flashaddr_t pc) {
  return pc / 2 < p->words ? p->word_fn[pc / 2] : p->n - 1;
}

/* Each vector slot holds "jmp handler": its words belong to the handler, which is then charged
 * for the whole interrupt from its entry on. */
static void own_vectors(qe_profile_t *p, const uint8_t *flash) {
  for (uint32_t v = 0; v < QE_VECTORS; v++) {
    uint32_t a = v * 4;
    uint16_t w1 = flash[a] | flash[a + 1] << 8, w2 = flash[a + 2] | flash[a + 3] << 8;
    if ((w1 & 0xFE0E) != 0x940C) continue;
    uint32_t target = ((uint32_t)(((w1 >> 3) & 0x3E) | (w1 & 1)) << 16 | w2) * 2;
    uint32_t row = row_at(p, target);
    own(p, row, a, a + 4);
    if (v) /* vector 0 is the reset */
      p->fn[row].vector = p->fn[row].vector == -1 ? (int32_t)v : -2;
  }
}

static qe_profile_t *build(qe_t *e) {
  if (!e->elf_path) {
    qe_set_error(e, "an erased board has no ELF to profile by");
    return NULL;
  }
  int fd = open(e->elf_path, O_RDONLY);
  if (fd < 0) {
    qe_set_error(e, "cannot reopen %s for its symbols", e->elf_path);
    return NULL;
  }
  elf_version(EV_CURRENT);
  Elf *elf = elf_begin(fd, ELF_C_READ, NULL);
  size_t n = 0;
  sym_t *syms = elf ? read_symbols(e, elf, &n) : NULL;
  qe_profile_t *p = NULL;
  if (syms) {
    p = calloc(1, sizeof *p);
    p->n = n + 1;
    p->fn = calloc(p->n, sizeof *p->fn);
    p->count = calloc(p->n, sizeof *p->count);
    p->words = (e->avr->flashend + 1) / 2;
    p->word_fn = malloc(p->words * sizeof *p->word_fn);
    p->word_cycles = calloc(p->words, sizeof *p->word_cycles);
    for (uint32_t w = 0; w < p->words; w++) p->word_fn[w] = n;
    snprintf(p->fn[n].name, sizeof p->fn[n].name, "(unattributed)");
    p->fn[n].vector = -1;
    /* Labels own the code up to the next symbol; sized functions then claim their bytes. */
    for (size_t i = 0; i < n; i++) {
      snprintf(p->fn[i].name, sizeof p->fn[i].name, "%s", syms[i].name);
      p->fn[i].addr = syms[i].sym.st_value;
      p->fn[i].vector = -1;
      if (!syms[i].sym.st_size)
        own(p, i, syms[i].sym.st_value, i + 1 < n ? syms[i + 1].sym.st_value : e->fw.flashsize);
    }
    for (size_t i = 0; i < n; i++)
      if (syms[i].sym.st_size)
        own(p, i, syms[i].sym.st_value, syms[i].sym.st_value + syms[i].sym.st_size);
    own_vectors(p, e->avr->flash);
    for (uint32_t w = 0; w < p->words; w++) p->fn[p->word_fn[w]].size += 2;
    free(syms);
  }
  if (elf) elf_end(elf);
  close(fd);
  return p;
}

int qe_profile_enable(qe_t *e, int on) {
  if (on && e->avr->gdb_port) {
    qe_set_error(e, "the profiler and the GDB server cannot run together");
    return QE_ERROR;
  }
  if (on && !e->prof && !(e->prof = build(e))) return QE_ERROR;
  if (e->prof) e->prof->on = on;
  return QE_OK;
}

int qe_profiling(const qe_t *e) { return e->prof && e->prof->on; }

void qe_profile_free(qe_t *e) {
  if (!e->prof) return;
  free(e->prof->fn);
  free(e->prof->count);
  free(e->prof->word_fn);
  free(e->prof->word_cycles);
  free(e->prof);
  e->prof = NULL;
}

static size_t copy_out(void *out, const void *from, size_t n, size_t size, size_t cap) {
  if (out) memcpy(out, from, (n < cap ? n : cap) * size);
  return n;
}

size_t qe_profile_functions(const qe_t *e, qe_profile_fn_t *out, size_t cap) {
  return e->prof ? copy_out(out, e->prof->fn, e->prof->n, sizeof *out, cap) : 0;
}

size_t qe_profile_counts(const qe_t *e, qe_profile_count_t *out, size_t cap) {
  return e->prof ? copy_out(out, e->prof->count, e->prof->n, sizeof *out, cap) : 0;
}

size_t qe_profile_word_cycles(const qe_t *e, uint64_t *out, size_t cap) {
  return e->prof ? copy_out(out, e->prof->word_cycles, e->prof->words, sizeof *out, cap) : 0;
}

size_t qe_profile_word_rows(const qe_t *e, uint32_t *out, size_t cap) {
  return e->prof ? copy_out(out, e->prof->word_fn, e->prof->words, sizeof *out, cap) : 0;
}

/* Cycles run at pc go to its row and its word; a pc beyond flash (a crash under way) has no
 * word, only the unattributed row. */
static inline void charge(qe_profile_t *p, avr_flashaddr_t pc, uint64_t cycles, int in_isr) {
  qe_profile_count_t *c = &p->count[row_at(p, pc)];
  c->cycles += cycles;
  if (in_isr) c->isr_cycles += cycles;
  if (pc / 2 < p->words) p->word_cycles[pc / 2] += cycles;
}

/* simavr 1.6's avr_callback_run_raw() step by step, so each part's cycles are known: the
 * instruction's go to its function and its first word, an interrupt's entry to its handler and
 * the vector slot's word (where the core jumps; the slot's jmp to the handler is charged there
 * too), a sleep to the sleep counter (sleep_cb in core.c). */
int qe_profiled_run(avr_t *avr) {
  qe_profile_t *p = qe_of(avr)->prof;
  avr_flashaddr_t pc = avr->pc, new_pc = pc;
  uint32_t from = row_at(p, pc);
  int ran = avr->state == cpu_Running, entered = 0;
  if (ran) {
    uint64_t c0 = avr->cycle;
    int in_isr = avr->interrupts.running_ptr > 0;
    new_pc = avr_run_one(avr);
    charge(p, pc, avr->cycle - c0, in_isr);
  }
  avr_cycle_count_t sleep = avr_cycle_timer_process(avr);
  avr->pc = new_pc;
  if (!qe_sleep_step(avr, sleep)) return avr->state;
  if ((avr->state == cpu_Running || avr->state == cpu_Sleeping) && avr->interrupt_state) {
    uint8_t depth = avr->interrupts.running_ptr;
    uint64_t c1 = avr->cycle;
    avr_service_interrupts(avr);
    if (avr->interrupts.running_ptr > depth) {
      p->count[row_at(p, avr->pc)].interrupts++;
      charge(p, avr->pc, avr->cycle - c1, 1);
      entered = 1;
    } else {
      charge(p, avr->pc, avr->cycle - c1, depth > 0);
    }
  }
  if (ran && !entered) {
    uint32_t to = row_at(p, avr->pc);
    if (to != from && avr->pc == p->fn[to].addr) p->count[to].calls++;
  }
  return avr->state;
}
