// FlowSculpt viewer — autosave and crash recovery. Each running application writes its session
// (the project: surface, edits, view, flow case and solution) to autosave-PID.toml in the
// autosave folder every so often while something has changed, and removes it when it closes
// cleanly. An autosave whose process is gone is what a crash left behind: the next start offers
// to recover it.
#pragma once

#include <string>
#include <vector>

namespace flowsculpt::gui {

/// The autosave folder: $FLOWSCULPT_AUTOSAVE_DIR, else $XDG_STATE_HOME/flowsculpt, else
/// ~/.local/state/flowsculpt ("" when none of them can be named).
std::string autosaveDirectory();

/// The autosave project of process `pid` in `dir`.
std::string autosavePathFor(const std::string& dir, long pid);

/// The autosaves in `dir` whose process no longer runs, newest first.
std::vector<std::string> recoverableAutosaves(const std::string& dir);

/// Removes an autosave project and the solution saved beside it (no error if absent).
void removeAutosave(const std::string& path);

}  // namespace flowsculpt::gui
