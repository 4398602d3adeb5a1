// The report document and its two renderers (Markdown, HTML).
#include "ess/check_job/document.hpp"

#include <algorithm>
#include <sstream>

namespace ess::checkjob::doc {

Span text(std::string s) { return {Span::Kind::Text, std::move(s)}; }
Span code(std::string s) { return {Span::Kind::Code, std::move(s)}; }
Span strong(std::string s) { return {Span::Kind::Strong, std::move(s)}; }

void Document::heading(int level, Inline s) {
  Block b;
  b.kind = Block::Kind::Heading;
  b.level = level;
  b.content = std::move(s);
  blocks.push_back(std::move(b));
}
void Document::paragraph(Inline s) {
  Block b;
  b.content = std::move(s);
  blocks.push_back(std::move(b));
}
void Document::table(Table t) {
  Block b;
  b.kind = Block::Kind::Table;
  b.table = std::move(t);
  blocks.push_back(std::move(b));
}
void Document::picture(std::string file, std::string caption) {
  Block b;
  b.kind = Block::Kind::Picture;
  b.file = std::move(file);
  b.content = {text(std::move(caption))};
  blocks.push_back(std::move(b));
}

// ---- Markdown ---------------------------------------------------------------------------------
namespace {

std::string mdInline(const Inline& in) {
  std::string o;
  for (const auto& s : in) {
    if (s.kind == Span::Kind::Code) o += "`" + s.text + "`";
    else if (s.kind == Span::Kind::Strong) o += "**" + s.text + "**";
    else o += s.text;
  }
  return o;
}

// A table cell: '|' would end the cell.
std::string mdCell(const Inline& in) {
  std::string o;
  for (char c : mdInline(in)) o += c == '|' ? std::string("\\|") : std::string(1, c);
  return o;
}

void mdTable(std::ostream& o, const Table& t) {
  o << "|";
  for (const auto& h : t.header) o << " " << mdCell(h) << " |";
  o << "\n|";
  for (std::size_t c = 0; c < t.header.size(); ++c) o << (c < t.right.size() && t.right[c] ? "---:|" : "---|");
  o << "\n";
  for (const auto& r : t.rows) {
    o << "|";
    for (const auto& cell : r) o << " " << mdCell(cell) << " |";
    o << "\n";
  }
}

}  // namespace

std::string toMarkdown(const Document& d) {
  std::ostringstream o;
  o << "# " << d.title << "\n\n";
  for (const auto& b : d.blocks) {
    switch (b.kind) {
      case Block::Kind::Heading: o << std::string(static_cast<std::size_t>(b.level), '#') << " " << mdInline(b.content); break;
      case Block::Kind::Paragraph: o << mdInline(b.content); break;
      case Block::Kind::Table: mdTable(o, b.table); break;
      case Block::Kind::Picture: o << "![" << mdInline(b.content) << "](" << b.file << ")"; break;
    }
    o << (b.kind == Block::Kind::Table ? "\n" : "\n\n");
  }
  return o.str();
}

// ---- HTML -------------------------------------------------------------------------------------
std::string escapeHtml(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '&': o += "&amp;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

namespace {

std::string htmlInline(const Inline& in) {
  std::string o;
  for (const auto& s : in) {
    if (s.kind == Span::Kind::Code) o += "<code>" + escapeHtml(s.text) + "</code>";
    else if (s.kind == Span::Kind::Strong) o += "<strong>" + escapeHtml(s.text) + "</strong>";
    else o += escapeHtml(s.text);
  }
  return o;
}

void htmlRow(std::ostream& o, const std::vector<Inline>& cells, const std::vector<bool>& right, const char* tag) {
  o << "<tr>";
  for (std::size_t c = 0; c < cells.size(); ++c)
    o << "<" << tag << (c < right.size() && right[c] ? " class=\"num\"" : "") << ">" << htmlInline(cells[c]) << "</" << tag
      << ">";
  o << "</tr>\n";
}

void htmlTable(std::ostream& o, const Table& t) {
  o << "<table>\n<thead>\n";
  htmlRow(o, t.header, t.right, "th");
  o << "</thead>\n<tbody>\n";
  for (const auto& r : t.rows) htmlRow(o, r, t.right, "td");
  o << "</tbody>\n</table>\n";
}

const char* kStyle =
    "body{font-family:sans-serif;max-width:1100px;margin:auto;padding:0 1em;line-height:1.4}"
    "table{border-collapse:collapse;margin:0.5em 0 1em}th,td{border:1px solid #aaa;padding:2px 8px;text-align:left}"
    "th{background:#eee}td.num,th.num{text-align:right}code{background:#f2f2f2;padding:0 3px}"
    "figure{margin:1em 0}img{max-width:100%}figcaption{color:#444;font-size:90%}";

}  // namespace

std::string toHtml(const Document& d, const std::function<std::string(const std::string&)>& picture_bytes) {
  std::ostringstream o;
  o << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" << escapeHtml(d.title)
    << "</title>\n<style>" << kStyle << "</style>\n</head>\n<body>\n<h1>" << escapeHtml(d.title) << "</h1>\n";
  for (const auto& b : d.blocks) {
    switch (b.kind) {
      case Block::Kind::Heading:
        o << "<h" << b.level << ">" << htmlInline(b.content) << "</h" << b.level << ">\n";
        break;
      case Block::Kind::Paragraph: o << "<p>" << htmlInline(b.content) << "</p>\n"; break;
      case Block::Kind::Table: htmlTable(o, b.table); break;
      case Block::Kind::Picture:
        o << "<figure><img alt=\"" << escapeHtml(b.file) << "\" src=\"data:image/png;base64,"
          << base64(picture_bytes(b.file)) << "\"><figcaption>" << htmlInline(b.content) << "</figcaption></figure>\n";
        break;
    }
  }
  o << "</body>\n</html>\n";
  return o.str();
}

std::string base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < in.size(); i += 3) {
    const std::size_t n = std::min<std::size_t>(3, in.size() - i);
    unsigned v = 0;
    for (std::size_t k = 0; k < 3; ++k) v = (v << 8) | (k < n ? static_cast<unsigned char>(in[i + k]) : 0u);
    for (std::size_t k = 0; k < 4; ++k) out += k <= n ? t[(v >> (18 - 6 * k)) & 63] : '=';
  }
  return out;
}

}  // namespace ess::checkjob::doc
