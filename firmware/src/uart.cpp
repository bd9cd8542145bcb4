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

ISR(USART0_RX_vect) { usb.on_rx(UDR0); }
ISR(USART0_UDRE_vect) { usb.on_udre(UDR0, UCSR0B); }
ISR(USART1_RX_vect) { radio.on_rx(UDR1); }
ISR(USART1_UDRE_vect) { radio.on_udre(UDR1, UCSR1B); }
ISR(USART2_RX_vect) { radio.on_rx(UDR2); }
ISR(USART2_UDRE_vect) { radio.on_udre(UDR2, UCSR2B); }
ISR(USART3_RX_vect) { radio.on_rx(UDR3); }
ISR(USART3_UDRE_vect) { radio.on_udre(UDR3, UCSR3B); }
