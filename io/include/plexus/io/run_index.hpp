// run.xdmf: one file that shows the fluid and the cells together in ParaView.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

namespace plexus::io {

// Writes <run_dir>/run.xdmf, which pulls the temporal collection of each series file
// ("fluid.xdmf", "cells.xdmf") in with XInclude (xi:include ... xpointer(//Xdmf/Domain/Grid)),
// so it is written once and stays valid while the series grow. Both XDMF readers of ParaView
// resolve XInclude (through libxml2). List only series the run writes: a missing file makes
// the whole index unreadable.
void write_run_index(const std::filesystem::path& run_dir, const std::vector<std::string>& series);

}  // namespace plexus::io
