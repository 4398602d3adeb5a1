#include "ess/register_job/register_job.hpp"

#include "ess/io/params_file.hpp"

namespace ess::regjob {

void declare(params::Schema& s, RegisterParams& p) { registration::declare(s, p.registration); }

RegisterParams readRegisterParams(const std::string& path) { return io::readParams<RegisterParams>(path); }

}  // namespace ess::regjob
