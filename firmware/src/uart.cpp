#include "uart.h"

#include <avr/interrupt.h>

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

void Uart::write(const uint8_t* p, uint8_t n) {
  uint8_t head = tx_head_;
  while (n--) {
    tx_[head] = *p++;
    head = static_cast<uint8_t>((head + 1) & (kTxSize - 1));
  }
  tx_head_ = head;
  regs_[kB] |= _BV(UDRIE0);  // the interrupt sends it
}

// One interrupt per received byte: the byte goes into the ring unless it is full (then it is
// lost, and its frame's checksum will say so). By hand, with four scratch registers: the
// compiler's version also saves r0, r1 and RAMPZ (68 cycles a byte with entry and exit, this
// about 50).
#define QH_RX_ISR(n, port)                                                              \
  ISR(USART##n##_RX_vect, ISR_NAKED) {                                                 \
    asm volatile(                                                                      \
        "push r24\n\t"                                                                  \
        "in r24, __SREG__\n\t"                                                          \
        "push r24\n\t"                                                                  \
        "push r25\n\t"                                                                  \
        "push r30\n\t"                                                                  \
        "push r31\n\t"                                                                  \
        "lds r25, %[udr]\n\t"                                                           \
        "lds r30, %[head]\n\t"                                                          \
        "mov r24, r30\n\t"                                                              \
        "inc r24\n\t"                                                                   \
        "andi r24, %[mask]\n\t"                                                         \
        "lds r31, %[tail]\n\t"                                                          \
        "cp r24, r31\n\t"                                                               \
        "breq 1f\n\t"                                                                   \
        "ldi r31, 0\n\t"                                                                \
        "subi r30, lo8(-(%[rx]))\n\t"                                                   \
        "sbci r31, hi8(-(%[rx]))\n\t"                                                   \
        "st Z, r25\n\t"                                                                 \
        "sts %[head], r24\n"                                                            \
        "1:\tpop r31\n\t"                                                              \
        "pop r30\n\t"                                                                   \
        "pop r25\n\t"                                                                   \
        "pop r24\n\t"                                                                   \
        "out __SREG__, r24\n\t"                                                         \
        "pop r24\n\t"                                                                   \
        "reti\n\t" ::[udr] "i"(&UDR##n),                                                \
        [head] "i"(reinterpret_cast<uint8_t*>(&port) + UartLayout::kHead),             \
        [tail] "i"(reinterpret_cast<uint8_t*>(&port) + UartLayout::kTail),             \
        [rx] "i"(reinterpret_cast<uint8_t*>(&port) + UartLayout::kRx),                 \
        [mask] "M"(UartLayout::kRxMask)                                                \
        : "memory");                                                                   \
  }

QH_RX_ISR(0, usb)
QH_RX_ISR(1, radio)
QH_RX_ISR(2, radio)
QH_RX_ISR(3, radio)
ISR(USART0_UDRE_vect) { usb.on_udre(UDR0, UCSR0B); }
ISR(USART1_UDRE_vect) { radio.on_udre(UDR1, UCSR1B); }
ISR(USART2_UDRE_vect) { radio.on_udre(UDR2, UCSR2B); }
ISR(USART3_UDRE_vect) { radio.on_udre(UDR3, UCSR3B); }
