#include "ess/nodes/teleop.hpp"

#include "ess/bridge/convert.hpp"
#include "ess/msgs/channels.hpp"

#include <ess_msgs/teleop_t.hpp>

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <stdexcept>
#include <termios.h>
#include <unistd.h>

namespace ess::nodes {

using navigation::JsEvent;
using navigation::kJsAxis;
using navigation::kJsButton;
namespace xbox = navigation::xbox;

JoystickDevice::JoystickDevice(const std::string& path) : path_(path) {
  fd_ = ::open(path.c_str(), O_RDONLY | O_NONBLOCK);
  if (fd_ < 0) throw std::runtime_error(path + ": cannot open the joystick: " + std::strerror(errno));
}

JoystickDevice::~JoystickDevice() {
  if (fd_ >= 0) ::close(fd_);
}

bool JoystickDevice::poll(std::int64_t, std::vector<JsEvent>& out) {
  if (fd_ < 0) return false;
  std::uint8_t buf[64 * navigation::kJsEventBytes];
  for (;;) {
    const ssize_t n = ::read(fd_, buf, sizeof buf);
    if (n > 0) {
      pending_.insert(pending_.end(), buf, buf + n);
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) break;
    // ENODEV (unplugged) or end of file: the pad is gone.
    ::close(fd_);
    fd_ = -1;
    break;
  }
  for (const auto& e : navigation::decodeJsEvents(pending_)) out.push_back(e);
  return fd_ >= 0;
}

RecordedPadStream::RecordedPadStream(std::vector<std::uint8_t> bytes, bool gone_at_end, std::string name)
    : events_(navigation::decodeJsEvents(bytes)), gone_at_end_(gone_at_end), name_(std::move(name)) {
  if (!bytes.empty()) throw std::invalid_argument(name_ + ": a partial js_event at the end (" + std::to_string(bytes.size()) + " bytes)");
}

bool RecordedPadStream::poll(std::int64_t now_us, std::vector<JsEvent>& out) {
  if (start_us_ < 0) start_us_ = now_us;
  const std::uint32_t t0 = events_.empty() ? 0 : events_.front().time_ms;
  while (next_ < events_.size() && static_cast<std::int64_t>(events_[next_].time_ms - t0) * 1000 <= now_us - start_us_)
    out.push_back(events_[next_++]);
  return !(gone_at_end_ && finished());
}

struct KeyboardPad::Saved {
  termios tio{};
  int flags = 0;
  bool ok = false;
};

KeyboardPad::KeyboardPad() : saved_(std::make_unique<Saved>()) {
  if (::tcgetattr(STDIN_FILENO, &saved_->tio) == 0) {
    termios raw = saved_->tio;
    raw.c_lflag &= static_cast<tcflag_t>(~(ICANON | ECHO));
    ::tcsetattr(STDIN_FILENO, TCSANOW, &raw);
    saved_->ok = true;
  }
  saved_->flags = ::fcntl(STDIN_FILENO, F_GETFL);
  ::fcntl(STDIN_FILENO, F_SETFL, saved_->flags | O_NONBLOCK);
}

KeyboardPad::~KeyboardPad() {
  if (saved_->ok) ::tcsetattr(STDIN_FILENO, TCSANOW, &saved_->tio);
  ::fcntl(STDIN_FILENO, F_SETFL, saved_->flags);
}

bool KeyboardPad::poll(std::int64_t now_us, std::vector<JsEvent>& out) {
  const auto ms = static_cast<std::uint32_t>(now_us / 1000);
  auto axis = [&](int n, double v) { out.push_back({ms, static_cast<std::int16_t>(v * 32767), kJsAxis, static_cast<std::uint8_t>(n)}); };
  auto button = [&](int n, bool v) { out.push_back({ms, static_cast<std::int16_t>(v), kJsButton, static_cast<std::uint8_t>(n)}); };
  char c;
  while (::read(STDIN_FILENO, &c, 1) == 1) {
    switch (c) {
      case 'q': return false;
      case 'r': rt_ = !rt_; axis(xbox::kRT, rt_ ? 1 : -1); break;
      case 't': lt_ = !lt_; axis(xbox::kLT, lt_ ? 1 : -1); break;
      case 'w': button(xbox::kLB, true); axis(xbox::kLeftY, -1); axis(xbox::kLeftX, 0); break;
      case 's': button(xbox::kLB, true); axis(xbox::kLeftY, 1); axis(xbox::kLeftX, 0); break;
      case 'a': button(xbox::kLB, true); axis(xbox::kLeftX, -1); axis(xbox::kLeftY, 0); break;
      case 'd': button(xbox::kLB, true); axis(xbox::kLeftX, 1); axis(xbox::kLeftY, 0); break;
      case ' ': button(xbox::kLB, false); axis(xbox::kLeftX, 0); axis(xbox::kLeftY, 0); break;
      case '1': case '2': case '3': case '4': case '0': {
        const int b = c == '0' ? xbox::kStart : c - '1';  // 1..4: A B X Y
        button(b, true);
        button(b, false);
        break;
      }
      default: break;
    }
  }
  return true;
}

void TeleopConfig::checkValid() const {
  pad.checkValid();
  if (cmd_period_us <= 0 || state_period_us <= 0 || cmd_timeout_us <= 0 || cmd_timeout_us > 1'000'000)
    throw std::invalid_argument("teleop: the periods must be > 0, cmd_timeout_us in (0, 1 s]");
}

namespace {
TeleopConfig checked(TeleopConfig c) {
  c.checkValid();
  return c;
}
}  // namespace

TeleopNode::TeleopNode(Bus& bus, TeleopConfig cfg, PadSource& source, WallTime::NowFn wall_now)
    : bus_(bus), cfg_(checked(std::move(cfg))), source_(source), time_(makeNodeTime(bus, cfg_.clock, [this](std::int64_t u, std::int64_t) { onTick(u); }, std::move(wall_now))),
      mapper_(cfg_.pad) {}

void TeleopNode::publishPad(bool lost) {
  ess_msgs::teleop_t m;
  m.version = m.kVersion;
  m.utime = time_->nowUs();
  if (!lost) {
    m.num_axes = xbox::kAxes;
    m.axes.assign(pad_.axes.begin(), pad_.axes.end());
    m.num_buttons = xbox::kButtons;
    m.buttons.assign(pad_.buttons.begin(), pad_.buttons.end());
  } else {
    m.num_axes = m.num_buttons = 0;  // no pad
  }
  bus_.publish(msgs::kTeleop, m);
}

void TeleopNode::sendCmd(double v, double w) {
  bridge::VelocityCommand c;
  c.utime = time_->nowUs();
  c.source = "teleop";
  c.v_mps = v;
  c.w_radps = w;
  c.timeout_us = cfg_.cmd_timeout_us;
  bus_.publish(msgs::kCmdVel, bridge::toLcm(c));
  ++commands_;
}

void TeleopNode::onTick(std::int64_t utime) {
  bus_.work().handled++;
  if (lost_) return;
  std::vector<JsEvent> events;
  const bool present = source_.poll(utime, events);
  bool changed = false;
  for (const auto& e : events) {
    const auto before = pad_;
    pad_.apply(e);
    if (before.axes != pad_.axes || before.buttons != pad_.buttons) {
      changed = true;
      // Every change is mapped (a press and its release in one poll are both seen).
      const auto in = mapper_.update(pad_);
      publishPad(false);
      if (in.stop) sendCmd(0, 0);
      intent_ = in;
    }
  }
  if (!present) {
    lost_ = true;
    ess::log::error(bus_.process(), ": the game pad (", source_.describe(), ") is gone: stopping the base");
    const auto in = mapper_.lost();
    if (in.stop || intent_.drive || intent_.teleop) sendCmd(0, 0);
    intent_ = in;
    publishPad(true);
    return;
  }
  if (!changed && utime >= next_state_us_) {
    publishPad(false);
    next_state_us_ = utime + cfg_.state_period_us;
  }
  if ((intent_.drive || intent_.teleop) && utime >= next_cmd_us_) {
    next_cmd_us_ = utime + cfg_.cmd_period_us;
    if (intent_.drive) sendCmd(intent_.v_mps, intent_.w_radps);
    else sendCmd(0, 0);  // LT held: the base stays stopped (teleop has priority)
  }
}

}  // namespace ess::nodes
