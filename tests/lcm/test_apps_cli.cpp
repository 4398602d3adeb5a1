// The LCM processes' command lines: --help, usage errors (exit 2), bad input (exit 1), and the
// deployment files resolve (ess-launch --dry-run).
#include "test_util.hpp"

#include <gtest/gtest.h>

using ess::test::runTool;

TEST(LcmAppsCliTest, HelpAndUsage) {
  ess::test::TempDir t;
  for (const std::string tool : {"ess-husky", "ess-leica", "ess-renderer", "ess-launch", "ess-nav", "ess-controller", "ess-teleop", "ess-planner"}) {
    const auto h = runTool(tool, "--help", t);
    EXPECT_EQ(h.status, 0) << tool;
    EXPECT_NE(h.out.find("usage: " + tool), std::string::npos) << tool;
    const auto u = runTool(tool, "--no-such-option", t);
    EXPECT_EQ(u.status, 2) << tool << ": " << u.err;
  }
  EXPECT_EQ(runTool("ess-leica", std::string(ESS_SOURCE_DIR) + "/datasets/worlds/cell", t).status, 2);  // --out missing
  EXPECT_EQ(runTool("ess-controller", std::string(ESS_SOURCE_DIR) + "/datasets/worlds/cell", t).status, 2);  // --run-dir missing
  EXPECT_EQ(runTool("ess-planner", "--world " + std::string(ESS_SOURCE_DIR) + "/datasets/worlds/cell", t).status, 2);  // --run-dir missing
  EXPECT_EQ(runTool("ess-planner", "--run-dir " + (t / "p"), t).status, 2);  // --world missing
  EXPECT_EQ(runTool("ess-teleop", "--device " + (t / "no-such-js") + " --url memq://", t).status, 1);  // no joystick
  const auto w = runTool("ess-planner", "--world " + (t / "no-such-world") + " --run-dir " + (t / "p") + " --url memq://", t);
  EXPECT_EQ(w.status, 1);  // a world that does not load: an error naming it
  EXPECT_NE(w.err.find("no-such-world"), std::string::npos) << w.err;
}

TEST(LcmAppsCliTest, BadInputIsAnErrorWithAReason) {
  ess::test::TempDir t;
  const auto w = runTool("ess-husky", t / "no-such-world --url memq://", t);
  EXPECT_EQ(w.status, 1);
  EXPECT_FALSE(w.err.empty());
  ess::test::writeText(t / "bad.ini", "[husky]\nmax_v_mps = 2.5\n");
  const auto p = runTool("ess-husky", std::string(ESS_SOURCE_DIR) + "/datasets/worlds/cell --url memq:// --params " + (t / "bad.ini"), t);
  EXPECT_EQ(p.status, 1);
  EXPECT_NE(p.err.find("max_v_mps"), std::string::npos) << p.err;
  ess::test::writeText(t / "cycle.ini", "[deploy]\nprocesses = a b\n[a]\ncommand = /bin/true\ndepends = b\n[b]\ncommand = /bin/true\ndepends = a\n");
  const auto c = runTool("ess-launch", (t / "cycle.ini") + " --dry-run", t);
  EXPECT_EQ(c.status, 1);
  EXPECT_NE(c.err.find("cycle"), std::string::npos) << c.err;
  ess::test::writeText(t / "unknown.ini", "[deploy]\nprocesses = a\n[a]\ncommand = $(nope)/x\n");
  const auto v = runTool("ess-launch", (t / "unknown.ini") + " --dry-run", t);
  EXPECT_EQ(v.status, 1);
  EXPECT_NE(v.err.find("$(nope)"), std::string::npos) << v.err;
}

TEST(LcmAppsCliTest, DeploymentFilesResolve) {
  ess::test::TempDir t;
  const std::string src = ESS_SOURCE_DIR;
  const auto s = runTool("ess-launch", src + "/params/deploy/sim.ini --dry-run --run-dir " + (t / "run") + " --set bin=" + ESS_BIN_DIR, t);
  ASSERT_EQ(s.status, 0) << s.err;
  EXPECT_NE(s.out.find("husky: " + std::string(ESS_BIN_DIR) + "/ess-husky " + src + "/datasets/worlds/factory"), std::string::npos) << s.out;
  EXPECT_NE(s.out.find("leica: "), std::string::npos);
  EXPECT_NE(s.out.find("(after husky)"), std::string::npos);
  EXPECT_NE(s.out.find("--out " + (t / "run") + "/scans"), std::string::npos) << s.out;
  const auto f = runTool("ess-launch", src + "/params/deploy/field.ini --dry-run --run-dir " + (t / "run"), t);
  ASSERT_EQ(f.status, 0) << f.err;
  EXPECT_NE(f.out.find("deployment field"), std::string::npos);
  // The field runs the navigation and the controller on the wall clock (no SIM_CLOCK there).
  EXPECT_NE(f.out.find("/ess-nav " + src + "/datasets/worlds/factory --params " + src + "/params/deploy/nodes.ini --clock-source wall"), std::string::npos) << f.out;
  EXPECT_NE(f.out.find("/ess-controller " + src + "/datasets/worlds/factory --run-dir"), std::string::npos) << f.out;
  EXPECT_EQ(s.out.find("--clock-source wall"), std::string::npos);  // the simulation: SIM_CLOCK
  // The mission (issue #15): the planner on the twin, the controller ending the deployment.
  EXPECT_NE(s.out.find("/ess-planner --world " + src + "/datasets/worlds/factory"), std::string::npos) << s.out;
  EXPECT_NE(s.out.find("--exit-at-end"), std::string::npos) << s.out;
  EXPECT_NE(f.out.find("/ess-planner --world " + src + "/datasets/worlds/factory"), std::string::npos) << f.out;
  // The field has no simulator: nothing publishes SIM_CLOCK or GROUND_TRUTH_POSE there.
  for (const char* sim : {"/ess-husky", "/ess-renderer", "/ess-leica"}) EXPECT_EQ(f.out.find(sim), std::string::npos) << sim << "\n" << f.out;
}
