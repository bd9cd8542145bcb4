/*
 * UART pump for USART0-3. simavr's RX buffer holds 64 bytes and drops the rest; bytes injected
 * before the firmware sets RXEN vanish. So host bytes wait in an unbounded queue here and are fed
 * only between XON and XOFF, starting in XOFF after open and after every reset.
 */
#include <stdlib.h>
#include <string.h>

#include <avr_uart.h>

#include "qe_internal.h"

static void ring_push(qe_bytes_t *q, const uint8_t *d, size_t n) {
  if (q->len + n > q->cap) {
    size_t cap = q->cap ? q->cap : 256;
    while (cap < q->len + n) cap *= 2;
    uint8_t *b = malloc(cap);
    for (size_t i = 0; i < q->len; i++) b[i] = q->buf[(q->head + i) % q->cap];
    free(q->buf);
    q->buf = b;
    q->cap = cap;
    q->head = 0;
  }
  for (size_t i = 0; i < n; i++) q->buf[(q->head + q->len + i) % q->cap] = d[i];
  q->len += n;
}

static size_t ring_pop(qe_bytes_t *q, uint8_t *d, size_t n) {
  if (n > q->len) n = q->len;
  for (size_t i = 0; i < n; i++) d[i] = q->buf[(q->head + i) % q->cap];
  q->head = q->len == n ? 0 : (q->head + n) % q->cap;
  q->len -= n;
  return n;
}

static void pump(qe_uart_t *u) {
  uint8_t b;
  /* each byte may fill simavr's buffer, whose XOFF clears u->xon synchronously */
  while (u->xon && ring_pop(&u->rx, &b, 1)) {
    u->st.in++;
    avr_raise_irq(u->irq + UART_IRQ_INPUT, b);
  }
}

/* Raised on every status read while the RX buffer is empty: keep it cheap. */
static void xon_cb(avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)value;
  qe_uart_t *u = param;
  u->xon = 1;
  if (u->rx.len) pump(u);
}

static void xoff_cb(avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  qe_uart_t *u = param;
  if (value) {
    u->xon = 0;
    u->st.xoff++;
  }
}

static void tx_cb(avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  qe_uart_t *u = param;
  uint8_t b = value;
  ring_push(&u->tx, &b, 1);
  u->st.out++;
}

/* A reset clears RXEN and flushes simavr's buffer: wait for the firmware's next XON. */
static void uart_reset(qe_t *e, void *param) {
  (void)param;
  for (int i = 0; i < QE_UARTS; i++) e->uart[i].xon = 0;
}

int qe_uart_init(qe_t *e) {
  for (int i = 0; i < QE_UARTS; i++) {
    qe_uart_t *u = &e->uart[i];
    /* default POLL_SLEEP usleeps on status polls and STDIO prints lines to the console */
    uint32_t flags = 0;
    avr_ioctl(e->avr, AVR_IOCTL_UART_SET_FLAGS('0' + i), &flags);
    u->irq = avr_io_getirq(e->avr, AVR_IOCTL_UART_GETIRQ('0' + i), 0);
    if (!u->irq) {
      qe_set_error(e, "simavr's atmega2560 has no UART%d", i);
      return -1;
    }
    avr_irq_register_notify(u->irq + UART_IRQ_OUT_XON, xon_cb, u);
    avr_irq_register_notify(u->irq + UART_IRQ_OUT_XOFF, xoff_cb, u);
    avr_irq_register_notify(u->irq + UART_IRQ_OUTPUT, tx_cb, u);
  }
  qe_on_reset(e, uart_reset, NULL);
  return 0;
}

void qe_uart_free(qe_t *e) {
  for (int i = 0; i < QE_UARTS; i++) {
    free(e->uart[i].rx.buf);
    free(e->uart[i].tx.buf);
  }
}

int qe_uart_write(qe_t *e, int port, const uint8_t *data, size_t len) {
  if (port < 0 || port >= QE_UARTS) {
    qe_set_error(e, "no UART%d (the atmega2560 has UART0-3)", port);
    return QE_ERROR;
  }
  ring_push(&e->uart[port].rx, data, len);
  pump(&e->uart[port]);
  return QE_OK;
}

size_t qe_uart_read(qe_t *e, int port, uint8_t *buf, size_t cap) {
  if (port < 0 || port >= QE_UARTS) return 0;
  return ring_pop(&e->uart[port].tx, buf, cap);
}
