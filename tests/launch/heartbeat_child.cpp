// A test child of ess-launch (tests/launch/test_supervisor.cpp): publishes authenticated
// heartbeats (ESS_PROCESS_NAME, its pid, ESS_HEARTBEAT_KEY) every 200 ms, health OK or, with
// `failed`, FAILED "stalled: ...", as a node whose work loop stopped progressing would; with
// `newtoken`, from the 6th heartbeat on under another token (as another start would).
#include "ess/msgs/channels.hpp"
#include "ess/nodes/bus.hpp"

#include <ess_msgs/heartbeat_t.hpp>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <thread>
#include <unistd.h>

int main(int argc, char** argv) {
  const bool failed = argc > 1 && std::strcmp(argv[1], "failed") == 0;
  const bool new_token = argc > 1 && std::strcmp(argv[1], "newtoken") == 0;
  const char* name = std::getenv("ESS_PROCESS_NAME");
  const auto key = ess::nodes::heartbeatKeyFromEnv();
  lcm::LCM lcm;
  if (!lcm.good() || !name) return 2;
  ess::nodes::Bus bus(lcm, name);
  for (std::int64_t seq = 0;; ++seq) {
    ess_msgs::heartbeat_t m;
    m.version = m.kVersion;
    m.utime = 0;
    m.wall_utime = ess::nodes::wallMicros();
    m.process = name;
    m.pid = static_cast<std::int32_t>(::getpid());
    m.seq = seq;
    m.health = failed ? m.FAILED : m.OK;
    m.status = failed ? "stalled: 10 clock ticks not handled for 11 s; test" : "test";
    m.progress = failed ? 0 : seq;
    m.token = new_token && seq >= 5 ? 67890 : 12345;
    m.auth = key ? ess::nodes::heartbeatAuth(*key, m) : 0;
    bus.publish(ess::msgs::kHeartbeat, m);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
}
