// ess::io's file-system guards and its CSV codec (issue #11 items 5, 10, 13).
#include "ess/common/error.hpp"
#include "ess/io/csv.hpp"
#include "ess/io/fs.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>

#include <filesystem>

namespace fs = std::filesystem;
using ess::test::TempDir;

TEST(Csv, QuotesOnlyWhatNeedsIt) {
  EXPECT_EQ(ess::io::csvField("plain"), "plain");
  EXPECT_EQ(ess::io::csvField(""), "");
  EXPECT_EQ(ess::io::csvField("a,b"), "\"a,b\"");
  EXPECT_EQ(ess::io::csvField("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(ess::io::csvField("two\nlines"), "\"two\nlines\"");
  EXPECT_EQ(ess::io::csvRow({"a", "b,c", ""}), "a,\"b,c\",\n");
}

TEST(Csv, ParsesRfc4180) {
  const auto rows = ess::io::parseCsv("h1,h2,h3\r\na,\"b,\"\"c\"\"\",\n\"multi\nline\",x,\"\"\n\nlast,1,2");
  ASSERT_EQ(rows.size(), 4u);  // the empty line is skipped
  EXPECT_EQ(rows[0], (std::vector<std::string>{"h1", "h2", "h3"}));
  EXPECT_EQ(rows[1], (std::vector<std::string>{"a", "b,\"c\"", ""}));
  EXPECT_EQ(rows[2], (std::vector<std::string>{"multi\nline", "x", ""}));
  EXPECT_EQ(rows[3], (std::vector<std::string>{"last", "1", "2"}));
  // Round trip.
  const std::vector<std::string> r = {"x,y", "\"", "a\r\nb", "", "plain"};
  EXPECT_EQ(ess::io::parseCsv(ess::io::csvRow(r)), (std::vector<std::vector<std::string>>{r}));
  EXPECT_THROW(ess::io::parseCsv("a,\"open\n", "f.csv"), ess::ParseError);
  try {
    ess::io::parseCsv("a\nb,\"x\"y\n", "f.csv");
    ADD_FAILURE();
  } catch (const ess::ParseError& e) {
    EXPECT_EQ(std::string(e.what()).find("f.csv:2:"), 0u) << e.what();
  }
}

TEST(RefuseOutputOverInputs, IsContainsOrInside) {
  TempDir t;
  fs::create_directories(t / "a/w/templates");
  ess::test::writeText(t / "a/w.bt", "x");
  const std::string w = t / "a/w";
  EXPECT_NO_THROW(ess::io::refuseOutputOverInputs(t / "a/out", {w, t / "a/w.bt"}));
  EXPECT_NO_THROW(ess::io::refuseOutputOverInputs(t / "a/w2", {w}));  // a name prefix is not a parent
  for (const std::string& out : {w, w + "/", w + "/templates/x", t / "a", t.str(), t / "a/./w", t / "a/w/../w/sub"}) {
    try {
      ess::io::refuseOutputOverInputs(out, {t / "a/w.bt", w});
      ADD_FAILURE() << out;
    } catch (const ess::IoError& e) {
      EXPECT_NE(std::string(e.what()).find("input"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(w), std::string::npos) << e.what();
    }
  }
  // Through a symbolic link too.
  fs::create_directory_symlink(w, t / "link");
  EXPECT_THROW(ess::io::refuseOutputOverInputs(t / "link/out", {w}), ess::IoError);
  EXPECT_THROW(ess::io::refuseOutputOverInputs(w + "/out", {t / "link"}), ess::IoError);
  EXPECT_THROW(ess::io::refuseOutputOverInputs(t / "a/w.bt", {t / "a/w.bt"}), ess::IoError);
}

TEST(StagingDir, RemovesStalePartialsOfDeadProcesses) {
  TempDir t;
  const std::string out = t / "o";
  fs::create_directories(out + ".partial-4194303/x");  // no such process
  fs::create_directories(out + ".partial-1");          // init: alive, kept
  fs::create_directories(out + ".partial-abc");        // not ours, kept
  {
    ess::io::StagingDir s(out, false);
    EXPECT_TRUE(fs::is_directory(s.path()));
  }
  EXPECT_FALSE(fs::exists(out + ".partial-4194303"));
  EXPECT_TRUE(fs::exists(out + ".partial-1"));
  EXPECT_TRUE(fs::exists(out + ".partial-abc"));
  EXPECT_FALSE(fs::exists(out));
}

TEST(StagingDir, CommitIntoAnExistingDirectoryReplacesFilesOnly) {
  TempDir t;
  const std::string out = t / "o";
  fs::create_directories(out);
  ess::test::writeText(out + "/keep.txt", "mine");
  ess::test::writeText(out + "/a.txt", "old");
  ess::test::writeText(out + "/stale.txt", "old");
  {
    ess::io::StagingDir s(out, true);
    ess::test::writeText(s.file("a.txt"), "new");
    ess::test::writeText(s.file("b.txt"), "new");
    s.commitInto({"stale.txt", "a.txt", "b.txt"});
  }
  EXPECT_EQ(ess::test::slurp(out + "/keep.txt"), "mine");
  EXPECT_EQ(ess::test::slurp(out + "/a.txt"), "new");
  EXPECT_EQ(ess::test::slurp(out + "/b.txt"), "new");
  EXPECT_FALSE(fs::exists(out + "/stale.txt"));
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(t.str())) ++n;
  EXPECT_EQ(n, 1u);  // no partial left
}

TEST(WriteFileAtomic, NamesTheFileAndTheReason) {
  TempDir t;
  try {
    ess::io::writeFileAtomic(t / "no/such/dir/f.json", "x");
    ADD_FAILURE();
  } catch (const ess::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("f.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("No such file or directory"), std::string::npos) << e.what();
  }
}
