#pragma once
// The game pad of Sec. 3.5.2: Linux joystick events (struct js_event, /dev/input/js*) into a pad
// state, and the pad state into the operator's intents with an Xbox 360 pad's mapping (xpad):
// RT held is the safety (nothing else counts without it); A: scan finished; B: resume; X: drive
// to the start and pause; Y: stop, the current position is the target SP; Start: clear the
// navigation's local map; LT: stop when pressed, TELEOP while held, autonomous on release;
// LB or RB held + left stick: drive, stop on release. Pure: bytes in, intents out.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace ess::navigation {

/// One Linux joystick event, as read(2) gives it from /dev/input/js* (8 bytes, little endian).
struct JsEvent {
  std::uint32_t time_ms = 0;  ///< the driver's timestamp
  std::int16_t value = 0;     ///< axis -32767..32767, button 0/1
  std::uint8_t type = 0;      ///< kJsButton / kJsAxis, | kJsInit for the initial state
  std::uint8_t number = 0;    ///< axis or button index
};
inline constexpr std::uint8_t kJsButton = 0x01, kJsAxis = 0x02, kJsInit = 0x80;
inline constexpr std::size_t kJsEventBytes = 8;
/// The events in `bytes` (whole 8-byte records; a trailing partial record is left in `bytes`).
std::vector<JsEvent> decodeJsEvents(std::vector<std::uint8_t>& bytes);
/// The 8 bytes of one event (recorded streams for tests, the keyboard mode).
std::array<std::uint8_t, kJsEventBytes> encodeJsEvent(const JsEvent& e);

/// Xbox 360 pad under the Linux xpad driver.
namespace xbox {
inline constexpr int kA = 0, kB = 1, kX = 2, kY = 3, kLB = 4, kRB = 5, kBack = 6, kStart = 7, kGuide = 8;
inline constexpr int kButtons = 11;
inline constexpr int kLeftX = 0, kLeftY = 1, kLT = 2, kRightX = 3, kRightY = 4, kRT = 5;
inline constexpr int kAxes = 8;
}  // namespace xbox

/// Axes in [-1, 1] (triggers: -1 released, +1 fully pressed) and buttons.
struct PadState {
  std::array<float, xbox::kAxes> axes{};
  std::array<bool, xbox::kButtons> buttons{};
  PadState();
  /// Applies one event (indices out of range are ignored).
  void apply(const JsEvent& e);
};

struct GamepadConfig {
  double max_v_mps = 0.5;      ///< full stick forward
  double max_w_radps = 0.8;    ///< full stick sideways
  double deadzone = 0.1;       ///< |stick| below this is 0
  double trigger_pressed = 0.0;  ///< a trigger axis above this counts as pressed
  void checkValid() const;
};

/// What the operator asks for at one moment.
struct PadIntent {
  bool safety = false;     ///< RT held
  bool teleop = false;     ///< LT held with the safety: the operator has the robot
  bool drive = false;      ///< LB or RB held with the safety: (v, w) from the left stick
  double v_mps = 0, w_radps = 0;
  bool stop = false;       ///< a zero command now (LT pressed, a drive released, the safety let go while driving)
  // Edges (pressed since the last update, with the safety held):
  bool a = false, b = false, x = false, y = false, start = false;
  bool teleop_in = false, teleop_out = false;
};

class GamepadMapper {
 public:
  explicit GamepadMapper(const GamepadConfig& cfg);
  PadIntent update(const PadState& pad);
  /// The pad is gone: everything released (a stop when it was driving or holding).
  PadIntent lost();

 private:
  GamepadConfig cfg_;
  PadState last_;
  bool teleop_ = false, drive_ = false;
};

}  // namespace ess::navigation
