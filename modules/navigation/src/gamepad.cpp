#include "ess/navigation/gamepad.hpp"

#include <cmath>
#include <stdexcept>

namespace ess::navigation {

std::vector<JsEvent> decodeJsEvents(std::vector<std::uint8_t>& bytes) {
  std::vector<JsEvent> out;
  const std::size_t n = bytes.size() / kJsEventBytes;
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint8_t* b = bytes.data() + k * kJsEventBytes;
    JsEvent e;
    e.time_ms = static_cast<std::uint32_t>(b[0]) | static_cast<std::uint32_t>(b[1]) << 8 | static_cast<std::uint32_t>(b[2]) << 16 |
                static_cast<std::uint32_t>(b[3]) << 24;
    e.value = static_cast<std::int16_t>(static_cast<std::uint16_t>(b[4] | b[5] << 8));
    e.type = b[6];
    e.number = b[7];
    out.push_back(e);
  }
  bytes.erase(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(n * kJsEventBytes));
  return out;
}

std::array<std::uint8_t, kJsEventBytes> encodeJsEvent(const JsEvent& e) {
  const auto v = static_cast<std::uint16_t>(e.value);
  return {static_cast<std::uint8_t>(e.time_ms), static_cast<std::uint8_t>(e.time_ms >> 8), static_cast<std::uint8_t>(e.time_ms >> 16),
          static_cast<std::uint8_t>(e.time_ms >> 24), static_cast<std::uint8_t>(v), static_cast<std::uint8_t>(v >> 8), e.type, e.number};
}

PadState::PadState() {
  axes[xbox::kLT] = -1.f;  // triggers rest at -1
  axes[xbox::kRT] = -1.f;
}

void PadState::apply(const JsEvent& e) {
  const std::uint8_t t = e.type & static_cast<std::uint8_t>(~kJsInit);
  if (t == kJsButton && e.number < buttons.size()) buttons[e.number] = e.value != 0;
  if (t == kJsAxis && e.number < axes.size()) axes[e.number] = std::max(-1.f, std::min(1.f, static_cast<float>(e.value) / 32767.f));
}

void GamepadConfig::checkValid() const {
  if (!(max_v_mps >= 0 && max_v_mps <= 1.0)) throw std::invalid_argument("gamepad: max_v_mps must be in [0, 1]");
  if (!(max_w_radps >= 0)) throw std::invalid_argument("gamepad: max_w_radps must be >= 0");
  if (!(deadzone >= 0 && deadzone < 1)) throw std::invalid_argument("gamepad: deadzone must be in [0, 1)");
  if (!(trigger_pressed > -1 && trigger_pressed < 1)) throw std::invalid_argument("gamepad: trigger_pressed must be in (-1, 1)");
}

GamepadMapper::GamepadMapper(const GamepadConfig& cfg) : cfg_(cfg) { cfg_.checkValid(); }

PadIntent GamepadMapper::update(const PadState& pad) {
  PadIntent i;
  auto dz = [&](float a) { return std::abs(a) < cfg_.deadzone ? 0.0 : static_cast<double>(a); };
  i.safety = pad.axes[xbox::kRT] > cfg_.trigger_pressed;
  const bool lt = pad.axes[xbox::kLT] > cfg_.trigger_pressed;
  auto edge = [&](int b) { return i.safety && pad.buttons[b] && !last_.buttons[b]; };
  i.a = edge(xbox::kA);
  i.b = edge(xbox::kB);
  i.x = edge(xbox::kX);
  i.y = edge(xbox::kY);
  i.start = edge(xbox::kStart);
  i.teleop = i.safety && lt;
  i.teleop_in = i.teleop && !teleop_;
  i.teleop_out = !i.teleop && teleop_;
  i.drive = i.safety && (pad.buttons[xbox::kLB] || pad.buttons[xbox::kRB]);
  if (i.drive) {
    i.v_mps = -dz(pad.axes[xbox::kLeftY]) * cfg_.max_v_mps;  // stick up is negative
    i.w_radps = -dz(pad.axes[xbox::kLeftX]) * cfg_.max_w_radps;  // stick left turns left
  }
  i.stop = i.teleop_in || (drive_ && !i.drive);
  teleop_ = i.teleop;
  drive_ = i.drive;
  last_ = pad;
  return i;
}

PadIntent GamepadMapper::lost() {
  PadIntent i;
  i.stop = teleop_ || drive_;
  i.teleop_out = teleop_;
  teleop_ = drive_ = false;
  last_ = PadState();
  return i;
}

}  // namespace ess::navigation
