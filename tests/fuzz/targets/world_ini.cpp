// Fuzz target: the world directory's INI readers: world.ini's [hall] (io::readHallIni) and a
// template's sidecar <name>.parts.ini (io::readTemplateParts), both on every input. Property:
// each returns or throws its documented errors (ess::ParseError, ess::IoError).
#include "../fuzz_util.hpp"
#include "ess/io/world_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ess;
  const std::string path = fuzz::inputFile(data, size, "in.ini");
  fuzz::readsOrRejects("readHallIni", [&] { (void)io::readHallIni(path); });
  fuzz::readsOrRejects("readTemplateParts", [&] { (void)io::readTemplateParts(path); });
  return 0;
}
