#pragma once
// ess-teleop's node (Sec. 3.5.2, issue #14): the operator's game pad on the bus. Its events come
// from a PadSource: the Linux joystick device (/dev/input/js*, struct js_event), a keyboard in a
// terminal, or a recorded event stream (the device's own bytes; tests). It publishes the pad's
// state on TELEOP (the controller reads the buttons from it) and drives: while RT (the safety)
// and LB or RB are held, the left stick's (v, w) on CMD_VEL as source "teleop" (which the base
// obeys over the autonomy); LT pressed stops the base and holds it (zero commands) while held; a
// released drive button or a pad that disappears stops it once.

#include "ess/navigation/gamepad.hpp"
#include "ess/nodes/bus.hpp"

#include <memory>
#include <string>
#include <vector>

namespace ess::nodes {

/// Where the pad's events come from.
class PadSource {
 public:
  virtual ~PadSource() = default;
  /// Appends the events due by the simulated time `now_us`; false once the pad is gone.
  virtual bool poll(std::int64_t now_us, std::vector<navigation::JsEvent>& out) = 0;
  virtual std::string describe() const = 0;
};

/// /dev/input/jsN, non-blocking. A device that cannot be opened throws (naming it); one that
/// disappears (ENODEV) makes poll() false.
class JoystickDevice : public PadSource {
 public:
  explicit JoystickDevice(const std::string& path);
  ~JoystickDevice() override;
  bool poll(std::int64_t now_us, std::vector<navigation::JsEvent>& out) override;
  std::string describe() const override { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
  std::vector<std::uint8_t> pending_;
};

/// A recorded js_event stream (the bytes a device gives): each event is due when its time_ms,
/// counted from the first event's, has passed in simulated time since the first poll. With
/// `gone_at_end`, the pad disappears after the last event.
class RecordedPadStream : public PadSource {
 public:
  RecordedPadStream(std::vector<std::uint8_t> bytes, bool gone_at_end, std::string name = "recording");
  bool poll(std::int64_t now_us, std::vector<navigation::JsEvent>& out) override;
  std::string describe() const override { return name_; }
  bool finished() const { return next_ >= events_.size(); }

 private:
  std::vector<navigation::JsEvent> events_;
  std::size_t next_ = 0;
  bool gone_at_end_;
  std::string name_;
  std::int64_t start_us_ = -1;
};

/// The keyboard of a terminal (raw mode, restored on destruction) as a pad: r toggles RT (the
/// safety), t toggles LT (teleop), w/s/a/d drive (LB with the stick), space stops, 1 2 3 4 are
/// A B X Y, 0 is Start, q quits (poll() false).
class KeyboardPad : public PadSource {
 public:
  KeyboardPad();
  ~KeyboardPad() override;
  bool poll(std::int64_t now_us, std::vector<navigation::JsEvent>& out) override;
  std::string describe() const override { return "keyboard"; }

 private:
  struct Saved;
  std::unique_ptr<Saved> saved_;
  bool rt_ = false, lt_ = false;
};

struct TeleopConfig {
  navigation::GamepadConfig pad;
  std::int64_t cmd_period_us = 100000;    ///< CMD_VEL period while driving or holding
  std::int64_t state_period_us = 200000;  ///< TELEOP period (and on every change)
  std::int64_t cmd_timeout_us = 300000;   ///< the commands' dead-man
  /// Where the time comes from ([clock] source): SIM_CLOCK or the steady clock (the field).
  NodeClockConfig clock;
  void checkValid() const;
};

class TeleopNode {
 public:
  /// `wall_now`: the clock read when cfg.clock is the wall clock (default the steady clock; tests).
  TeleopNode(Bus& bus, TeleopConfig cfg, PadSource& source, WallTime::NowFn wall_now = {});
  bool padLost() const { return lost_; }
  /// The node's clock (the process's loop polls it).
  NodeTime& time() { return *time_; }
  std::size_t commands() const { return commands_; }
  const navigation::PadState& pad() const { return pad_; }

 private:
  void onTick(std::int64_t utime);
  void publishPad(bool lost);
  void sendCmd(double v, double w);

  Bus& bus_;
  TeleopConfig cfg_;
  PadSource& source_;
  std::unique_ptr<NodeTime> time_;
  navigation::PadState pad_;
  navigation::GamepadMapper mapper_;
  navigation::PadIntent intent_;
  bool lost_ = false;
  std::int64_t next_cmd_us_ = -1, next_state_us_ = -1;
  std::size_t commands_ = 0;
};

}  // namespace ess::nodes
