#pragma once
// A small report document: headings, paragraphs of text / code / strong spans, tables and
// pictures, written once and rendered as Markdown (report.md) or as real HTML (report.html: text
// escaped, <code>, <strong>, <table>, pictures inline) - never Markdown pasted into HTML.

#include <functional>
#include <string>
#include <vector>

namespace ess::checkjob::doc {

struct Span {
  enum class Kind { Text, Code, Strong } kind = Kind::Text;
  std::string text;
};
using Inline = std::vector<Span>;
Span text(std::string s);
Span code(std::string s);
Span strong(std::string s);

struct Table {
  std::vector<Inline> header;
  std::vector<bool> right;  ///< per column: right-aligned (numbers)
  std::vector<std::vector<Inline>> rows;
};

struct Block {
  enum class Kind { Heading, Paragraph, Table, Picture } kind = Kind::Paragraph;
  int level = 1;    ///< heading level
  Inline content;   ///< heading / paragraph text; the picture's caption
  Table table;
  std::string file;  ///< picture file, relative to the report
};

struct Document {
  std::string title;
  std::vector<Block> blocks;
  void heading(int level, Inline s);
  void paragraph(Inline s);
  void table(Table t);
  void picture(std::string file, std::string caption);
};

/// GitHub-flavoured Markdown.
std::string toMarkdown(const Document& d);
/// A standalone HTML page; `picture_bytes(file)` gives a picture's PNG bytes, inlined as a data URI.
std::string toHtml(const Document& d, const std::function<std::string(const std::string&)>& picture_bytes);

std::string escapeHtml(const std::string& s);
std::string base64(const std::string& bytes);

}  // namespace ess::checkjob::doc
