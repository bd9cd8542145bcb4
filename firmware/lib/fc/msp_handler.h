// MSP request dispatch: every complete request becomes at most one reply frame. Pure and
// host-testable; what only the hardware knows comes through the abstract Board.
#pragma once
#include <stdint.h>

#include "config.h"
#include "msp_encoder.h"
#include "msp_parser.h"
#include "protocol_gen.h"
#include "stabilizer.h"

namespace fc {

class Board {
 public:
  virtual void raw_imu(proto::RawImuOut& out) = 0;  // MultiWii scaling, zeros without an IMU
  virtual uint16_t i2c_errors() = 0;
  virtual uint16_t stack_free() = 0;              // bytes the stack has never reached
  virtual uint8_t reset_cause() = 0;              // MCUSR at boot
  virtual uint32_t build_hash() = 0;              // the digest of the running flash image
  virtual uint8_t vbat() = 0;                     // battery voltage, 0.1 V (0: not read yet)
  virtual void save_config(const Config& c) = 0;  // EEPROM_WRITE, QH_TRAJ_CMD save
  virtual void save_lock(bool locked, uint32_t key) = 0;  // QH_LOCK, kept beside the config
  // QH_BARO: the barometer's latest reading; a board without one reports all zeros.
  virtual void baro(proto::QhBaroOut& out);

 protected:
  ~Board() = default;
};

class MspHandler {
 public:
  MspHandler(Stabilizer& fc, Board& board) : fc_(fc), board_(board) {}

  void set_lock(bool locked, uint32_t key) {  // the lock as stored, at boot
    locked_ = locked;
    key_ = key;
  }
  bool locked() const { return locked_; }

  // Passes one received byte through a port's parser and handles a request it completes.
  // Returns the length of the reply written to out (kMspFrameMax bytes), 0 for none.
  uint8_t feed(MspParser& port, uint8_t byte, uint32_t now_ms, uint8_t* out) {
    return dispatch(port, port.feed(byte), now_ms, out);
  }
  // The same for a parser result the caller got itself: counts a failure, handles a frame.
  uint8_t dispatch(const MspParser& port, MspParser::Result r, uint32_t now_ms, uint8_t* out);
  uint8_t handle(uint8_t cmd, const uint8_t* payload, uint8_t size, uint32_t now_ms, uint8_t* out);

 private:
  uint8_t bad_value(uint8_t cmd, uint8_t* out);
  uint8_t traj_status(uint8_t cmd, uint32_t now_ms, uint8_t* out);
  uint8_t baro(uint8_t cmd, uint8_t* out);
  uint8_t settings(uint8_t cmd, const uint8_t* payload, uint32_t now_ms, uint8_t* out);
  uint8_t misc(uint8_t cmd, uint8_t* out);
  uint8_t set_misc(uint8_t cmd, const proto::SetMiscIn& in, uint8_t* out);

  uint8_t lock(uint8_t cmd, const proto::QhLockIn& in, uint32_t now_ms, uint8_t* out);
  bool key_fits(const proto::QhLockIn& in);

  Stabilizer& fc_;
  Board& board_;
  bool locked_ = false;
  uint32_t key_ = 0;          // the board's key, set by the lock that locked it
  uint16_t bad_keys_ = 0;     // wrong keys since boot
  uint8_t bad_streak_ = 0;    // wrong keys in a row: the wait doubles with each
  uint32_t retry_at_ms_ = 0;  // QH_LOCK refuses every key until then
  bool waiting_ = false;
};

}  // namespace fc
