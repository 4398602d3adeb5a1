// ess::launch's deployment model, in-process: variables, quoting, start order, errors, --set.
#include "test_util.hpp"

#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/launch/deployment.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>

using namespace ess;

TEST(LaunchDeploymentTest, ResolvesVariablesQuotesAndOrder) {
  test::TempDir t;  // the root: the file is <root>/params/deploy/d.ini
  std::filesystem::create_directories(t / "params/deploy");
  test::writeText(t / "params/deploy/d.ini",
                  "[deploy]\nname = demo\nlogger = false\nprocesses = b a c\n[vars]\nw = $(root)/w\n"
                  "[a]\ncommand = tools/a\nargs = --in $(w) 'two words' --x=$(k)\nenv = K=$(k)\n"
                  "[b]\ncommand = /bin/b\ndepends = a\n[c]\ncommand = /bin/c\nenabled = false\n");
  const auto d = launch::readDeployment(t / "params/deploy/d.ini", {{"k", "v"}}, t / "run");
  EXPECT_EQ(d.name, "demo");
  EXPECT_FALSE(d.logger);
  EXPECT_EQ(d.run_dir, t / "run");
  ASSERT_EQ(d.processes.size(), 2u);  // c disabled; a before b
  EXPECT_EQ(d.processes[0].name, "a");
  EXPECT_EQ(d.processes[0].command, t.str() + "/tools/a");
  EXPECT_EQ(d.processes[0].args, (std::vector<std::string>{"--in", t.str() + "/w", "two words", "--x=v"}));
  EXPECT_EQ(d.processes[0].env.at("K"), "v");
  EXPECT_EQ(d.processes[1].name, "b");
  std::ostringstream o;
  launch::describe(d, o);
  EXPECT_NE(o.str().find("b: /bin/b (after a)"), std::string::npos) << o.str();
  EXPECT_NE(o.str().find("logger off"), std::string::npos);
}

TEST(LaunchDeploymentTest, ErrorsNameTheFileAndKey) {
  test::TempDir t;
  auto fails = [&](const std::string& text, const std::string& what) {
    test::writeText(t / "bad.ini", text);
    try {
      launch::readDeployment(t / "bad.ini", {}, t / "run");
      ADD_FAILURE() << "no error for " << text;
    } catch (const ParseError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("bad.ini"), std::string::npos) << e.what();
    }
  };
  fails("[deploy]\nprocesses = a b\n[a]\ncommand = x\ndepends = b\n[b]\ncommand = y\ndepends = a\n", "cycles");
  fails("[deploy]\nprocesses = a\n[a]\ncommand = x\ndepends = z\n", "depends");
  fails("[deploy]\nprocesses = a\n[a]\ncommand = $(nope)\n", "$(nope)");
  fails("[deploy]\nprocesses = a\n[a]\ncommand = x\nstop_signal = SIGFOO\n", "stop_signal");
  fails("[deploy]\nprocesses = a\n", "section");
  // A typo is an error naming the line and the nearest key, never a silent default.
  fails("[deploy]\nprocesses = a\n[a]\ncommand = x\nrespwn = false\n", "bad.ini:5: unknown key 'respwn' in [a] (did you mean 'respawn'?)");
  fails("[deploy]\nprocesses = a\n[a]\ncommand = x\n[b]\ncommand = y\n", "bad.ini:6: unknown section [b]");
}

TEST(LaunchDeploymentTest, VarOverrides) {
  EXPECT_EQ(launch::parseVarOverrides("a=1,b=x=y"), (std::map<std::string, std::string>{{"a", "1"}, {"b", "x=y"}}));
  EXPECT_TRUE(launch::parseVarOverrides("").empty());
  EXPECT_THROW(launch::parseVarOverrides("a=1,=2"), UsageError);
  EXPECT_THROW(launch::parseVarOverrides("novalue"), UsageError);
}
