// Fuzz target: the layout reader (world::parseLayout, thesis Fig. A.3). Property: it returns a
// layout or throws ess::ParseError; a returned layout has unique non-empty names and filenames,
// finite numbers, and writes and reads back to the same rows.
#include "../fuzz_util.hpp"
#include "ess/world/layout.hpp"

#include <cmath>
#include <set>
#include <sstream>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ess;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  world::Layout layout;
  if (!fuzz::readsOrRejects("parseLayout", [&] { layout = world::parseLayout(in, "fuzz.tsv"); })) return 0;
  std::set<std::string> names;
  for (const auto& o : layout.objects) {
    if (o.name.empty() || o.filename.empty()) fuzz::bug("an empty name or filename was accepted");
    if (!names.insert(o.name).second) fuzz::bug("a duplicate name was accepted: " + o.name);
    if (!o.xyz.allFinite() || !o.rpy.allFinite()) fuzz::bug("a non-finite number was accepted");
  }
  std::stringstream again;
  world::writeLayout(again, layout);
  world::Layout back;
  if (!fuzz::readsOrRejects("parseLayout (written back)", [&] { back = world::parseLayout(again, "written.tsv"); }))
    fuzz::bug("a layout that was read does not read back after writeLayout");
  if (back.objects.size() != layout.objects.size()) fuzz::bug("writeLayout + parseLayout changed the row count");
  for (std::size_t i = 0; i < back.objects.size(); ++i)
    if (back.objects[i].name != layout.objects[i].name || back.objects[i].filename != layout.objects[i].filename)
      fuzz::bug("writeLayout + parseLayout changed row " + std::to_string(i));
  return 0;
}
