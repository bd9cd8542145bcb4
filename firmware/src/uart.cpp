#include "uart.h"

#include <avr/interrupt.h>
#include <string.h>

static_assert((Uart::kRxSize & (Uart::kRxSize - 1)) == 0 &&
                  (Uart::kTxSize & (Uart::kTxSize - 1)) == 0,
              "ring sizes are powers of two");

namespace {
volatile uint8_t* const kUsart[4] = {&UCSR0A, &UCSR1A, &UCSR2A, &UCSR3A};
}

Uart usb, radio;

void Uart::begin(uint8_t usart, uint32_t baud) {
  end();
  regs_ = kUsart[usart];
  // Double speed, rounded as Arduino does: 115200 baud is 117647 at 16 MHz (2.1 % fast).
  const uint16_t ubrr = static_cast<uint16_t>((F_CPU / 4 / baud - 1) / 2);
  regs_[0] = _BV(U2X0);
  regs_[kUbrrH] = static_cast<uint8_t>(ubrr >> 8);
  regs_[kUbrrL] = static_cast<uint8_t>(ubrr);
  regs_[kC] = _BV(UCSZ01) | _BV(UCSZ00);  // 8N1
  regs_[kB] = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

void Uart::end() {
  if (regs_) regs_[kB] = 0;
  regs_ = nullptr;
  rx_head_ = rx_tail_ = tx_head_ = tx_tail_ = 0;
}

// In at most two runs, up to the ring's end and from its start: a byte-by-byte copy with the
// index wrapped each time cost ~10 cycles a byte, more than the telemetry reply's other copies.
void Uart::write(const uint8_t* p, uint8_t n) {
  const uint8_t head = tx_head_, room = static_cast<uint8_t>(kTxSize - head);
  const uint8_t first = n < room ? n : room;
  memcpy(const_cast<uint8_t*>(tx_) + head, p, first);
  memcpy(const_cast<uint8_t*>(tx_), p + first, n - first);
  // the interrupt reads a byte only once the head has passed it: the copies come first
  asm volatile("" ::: "memory");
  tx_head_ = static_cast<uint8_t>((head + n) & (kTxSize - 1));
  regs_[kB] |= _BV(UDRIE0);  // the interrupt sends it
}

// The hand-written interrupts' scratch registers r24, r25, r30, r31 and SREG.
#define QH_ISR_SAVE \
  "push r24\n\tin r24, __SREG__\n\tpush r24\n\tpush r25\n\tpush r30\n\tpush r31\n\t"
#define QH_ISR_RESTORE \
  "pop r31\n\tpop r30\n\tpop r25\n\tpop r24\n\tout __SREG__, r24\n\tpop r24\n\treti\n\t"

// One interrupt per received byte: the byte goes into the ring unless it is full (then it is
// lost, and its frame's checksum will say so). By hand, with four scratch registers: the
// compiler's version also saves r0, r1 and RAMPZ (68 cycles a byte with entry and exit, this
// about 50).
#define QH_RX_ISR(n, port)                                                          \
  ISR(USART##n##_RX_vect, ISR_NAKED) {                                              \
    asm volatile(QH_ISR_SAVE                                                        \
                 "lds r25, %[udr]\n\t"                                              \
                 "lds r30, %[head]\n\t"                                             \
                 "mov r24, r30\n\t"                                                 \
                 "inc r24\n\t"                                                      \
                 "andi r24, %[mask]\n\t"                                            \
                 "lds r31, %[tail]\n\t"                                             \
                 "cp r24, r31\n\t"                                                  \
                 "breq 1f\n\t"                                                      \
                 "ldi r31, 0\n\t"                                                   \
                 "subi r30, lo8(-(%[rx]))\n\t"                                      \
                 "sbci r31, hi8(-(%[rx]))\n\t"                                      \
                 "st Z, r25\n\t"                                                    \
                 "sts %[head], r24\n"                                               \
                 "1:\t" QH_ISR_RESTORE ::[udr] "i"(&UDR##n),                        \
                 [head] "i"(reinterpret_cast<uint8_t*>(&port) + UartLayout::kHead), \
                 [tail] "i"(reinterpret_cast<uint8_t*>(&port) + UartLayout::kTail), \
                 [rx] "i"(reinterpret_cast<uint8_t*>(&port) + UartLayout::kRx),     \
                 [mask] "M"(int{UartLayout::kRxMask})                               \
                 : "memory");                                                       \
  }

QH_RX_ISR(0, usb)
QH_RX_ISR(1, radio)
QH_RX_ISR(2, radio)
QH_RX_ISR(3, radio)

// One interrupt per byte sent, by hand for the same reason (the compiler's, ~70 cycles a byte
// with entry and exit, this ~51): the next byte from the ring, and the interrupt disabled once
// the ring is empty (also when write() re-enabled it as the last byte left).
#define QH_UDRE_ISR(n, port)                                                          \
  ISR(USART##n##_UDRE_vect, ISR_NAKED) {                                              \
    asm volatile(QH_ISR_SAVE                                                          \
                 "lds r24, %[tail]\n\t"                                               \
                 "lds r25, %[head]\n\t"                                               \
                 "cp r24, r25\n\t"                                                    \
                 "breq 1f\n\t"                                                        \
                 "mov r30, r24\n\t"                                                   \
                 "ldi r31, 0\n\t"                                                     \
                 "subi r30, lo8(-(%[tx]))\n\t"                                        \
                 "sbci r31, hi8(-(%[tx]))\n\t"                                        \
                 "ld r30, Z\n\t"                                                      \
                 "sts %[udr], r30\n\t"                                                \
                 "inc r24\n\t"                                                        \
                 "andi r24, %[mask]\n\t"                                              \
                 "sts %[tail], r24\n\t"                                               \
                 "cp r24, r25\n\t"                                                    \
                 "brne 2f\n"                                                          \
                 "1:\tlds r24, %[ucsrb]\n\t"                                          \
                 "cbr r24, %[udrie]\n\t"                                              \
                 "sts %[ucsrb], r24\n"                                                \
                 "2:\t" QH_ISR_RESTORE ::[udr] "i"(&UDR##n),                          \
                 [ucsrb] "i"(&UCSR##n##B),                                            \
                 [head] "i"(reinterpret_cast<uint8_t*>(&port) + UartLayout::kTxHead), \
                 [tail] "i"(reinterpret_cast<uint8_t*>(&port) + UartLayout::kTxTail), \
                 [tx] "i"(reinterpret_cast<uint8_t*>(&port) + UartLayout::kTx),       \
                 [mask] "M"(UartLayout::kTxMask), [udrie] "M"(_BV(UDRIE0))            \
                 : "memory");                                                         \
  }

QH_UDRE_ISR(0, usb)
QH_UDRE_ISR(1, radio)
QH_UDRE_ISR(2, radio)
QH_UDRE_ISR(3, radio)
