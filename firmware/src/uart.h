// Interrupt-driven USART with ring buffers, in place of Arduino's HardwareSerial: its virtual
// calls and ~120-cycle interrupts made serial bytes the largest item in the emulated duty
// cycle. Two instances: `usb` on USART0 and `radio` on whichever of USART1..3 the config names
// (only the enabled port raises interrupts, so they can share one set of buffers).
#pragma once
#include <avr/io.h>
#include <stddef.h>
#include <stdint.h>

struct UartLayout;

class Uart {
  friend struct UartLayout;

 public:
  // Many ticks of bytes at 115200 baud (~12 each): a QH_SET_CONFIG's EEPROM writes keep the
  // loop busy ~19 ms (3.4 ms per changed byte), through which the host's stream (~112 B of
  // HIL frames and requests) must wait here; 64 B lost a frame. And requests wait here while
  // the transmit ring lacks room for their replies: a ground tool's burst of 39 requests
  // (234 B) whose replies are 2-8 times their size overflowed 128 B.
  static constexpr uint16_t kRxSize = 256;
  static constexpr uint8_t kTxSize = 128;  // MultiWii's TX buffer: two of the largest replies

  void begin(uint8_t usart, uint32_t baud);  // usart 0..3
  void end();

  bool available() const { return rx_head_ != rx_tail_; }
  uint8_t read() {  // only when available()
    const uint8_t c = rx_[rx_tail_];
    rx_tail_ = static_cast<uint8_t>((rx_tail_ + 1) & (kRxSize - 1));
    return c;
  }
  // The received bytes from the oldest on, up to the ring's end: their count, p at the first.
  // skip(n) then consumes n of them.
  uint8_t peek(const uint8_t*& p) const {
    const uint8_t head = rx_head_, tail = rx_tail_;
    // the interrupt stores a byte before it advances the head: read the bytes after the head
    asm volatile("" ::: "memory");
    p = const_cast<const uint8_t*>(rx_) + tail;
    return static_cast<uint8_t>(head >= tail ? head - tail : kRxSize - tail);
  }
  void skip(uint8_t n) { rx_tail_ = static_cast<uint8_t>((rx_tail_ + n) & (kRxSize - 1)); }
  uint8_t tx_free() const {
    return static_cast<uint8_t>((tx_tail_ - tx_head_ - 1) & (kTxSize - 1));
  }
  void write(const uint8_t* p, uint8_t n);  // only n <= tx_free()

 private:
  static constexpr uint8_t kB = 1, kC = 2, kUbrrL = 4, kUbrrH = 5;  // from UCSRnA

  volatile uint8_t* regs_ = nullptr;  // UCSRnA of the open USART
  volatile uint8_t rx_head_ = 0, rx_tail_ = 0, tx_head_ = 0, tx_tail_ = 0;
  volatile uint8_t rx_[kRxSize];  // volatile: shared with the interrupts, in order with the indices
  volatile uint8_t tx_[kTxSize];
};

extern Uart usb, radio;

// Where the interrupts find a port's rings (uart.cpp).
struct UartLayout {
  static constexpr uint8_t kRxMask = Uart::kRxSize - 1, kTxMask = Uart::kTxSize - 1;
  static constexpr size_t kHead = offsetof(Uart, rx_head_), kTail = offsetof(Uart, rx_tail_),
                          kRx = offsetof(Uart, rx_), kTxHead = offsetof(Uart, tx_head_),
                          kTxTail = offsetof(Uart, tx_tail_), kTx = offsetof(Uart, tx_);
};
