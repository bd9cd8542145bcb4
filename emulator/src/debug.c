/* Debug aids: a VCD trace of chosen signals and simavr's GDB server for avr-gdb. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <avr_ioport.h>
#include <avr_uart.h>
#include <sim_gdb.h>

#include "qe_internal.h"

#define QE_VCD_FLUSH_US 10000
#define QE_VCD_DEFAULT "motor1,motor2,motor3,motor4,uart0_tx"

static avr_irq_t *signal_irq(qe_t *e, const char *name, int *bits) {
  char want[16];
  *bits = 1;
  for (int i = 0; i < QE_MOTORS; i++) {
    snprintf(want, sizeof want, "motor%d", i + 1);
    if (!strcmp(name, want)) return e->motor[i].pin;
  }
  *bits = 8;
  for (int i = 0; i < QE_UARTS; i++) {
    snprintf(want, sizeof want, "uart%d_tx", i);
    if (!strcmp(name, want)) return e->uart[i].irq + UART_IRQ_OUTPUT;
    snprintf(want, sizeof want, "uart%d_rx", i);
    if (!strcmp(name, want)) return e->uart[i].irq + UART_IRQ_INPUT;
  }
  *bits = 1;
  if (name[0] == 'P' && name[1] >= 'A' && name[1] <= 'L' && name[2] >= '0' && name[2] <= '7' &&
      !name[3])
    return avr_io_getirq(e->avr, AVR_IOCTL_IOPORT_GETIRQ(name[1]), IOPORT_IRQ_PIN0 + name[2] - '0');
  return NULL;
}

int qe_vcd_init(qe_t *e, const char *path, const char *signals) {
  e->vcd = calloc(1, sizeof *e->vcd);
  avr_vcd_init(e->avr, path, e->vcd, QE_VCD_FLUSH_US);
  char *list = strdup(signals && *signals ? signals : QE_VCD_DEFAULT);
  int rc = 0;
  for (char *save, *s = strtok_r(list, ",", &save); s; s = strtok_r(NULL, ",", &save)) {
    int bits;
    avr_irq_t *irq = signal_irq(e, s, &bits);
    if (!irq) {
      qe_set_error(e,
                   "unknown VCD signal \"%s\" (motor1-4, uart0-3_tx/_rx, "
                   "P<port><bit> like PE3)",
                   s);
      rc = -1;
      break;
    }
    if (avr_vcd_add_signal(e->vcd, irq, bits, s)) {
      qe_set_error(e, "too many VCD signals");
      rc = -1;
      break;
    }
  }
  free(list);
  if (!rc && avr_vcd_start(e->vcd)) {
    qe_set_error(e, "cannot write VCD file %s", path);
    rc = -1;
  }
  return rc;
}

void qe_vcd_close(qe_t *e) {
  if (!e->vcd) return;
  avr_vcd_close(e->vcd);
  free(e->vcd);
  e->vcd = NULL;
}

/* The core starts halted, as with simavr -g: attach avr-gdb, set breakpoints, continue. */
int qe_gdb_init(qe_t *e, int port) {
  e->avr->gdb_port = port;
  if (avr_gdb_init(e->avr)) {
    qe_set_error(e, "cannot open the GDB server on port %d", port);
    return -1;
  }
  e->avr->state = cpu_Stopped;
  return 0;
}
