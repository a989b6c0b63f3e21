// FlowSculpt viewer — the Dear ImGui panels: menus, sculpt tools, edit list, messages, status,
// progress, and the viewport overlays (brush cursor, tool handle, axis triad, colour legend).
#pragma once

#include "app/NewFlowCase.h"
#include "app/gui/FileDialog.h"

#include <string>
#include <vector>

namespace flowsculpt::gui {

class Viewer;

struct PanelState {
    FileDialog dialog;
    bool showHelp = false;
    bool quit = false;
    double frameMs = 0;
    int figure = 0;  ///< the figure of merit the history plot shows
    /// The new-flow-case panel: its choices, the folder the case goes to, the last estimate.
    bool showNewCase = false;
    app::NewFlowCase newCase;
    std::string caseFolder;
    std::string estimate;
    bool estimateStale = true;
    /// Autosaves a crash left (Autosave.h), offered for recovery at start; those recovered,
    /// removed when this session closes cleanly.
    std::vector<std::string> recoverable, recovered;
};

void drawPanels(Viewer& v, PanelState& state);

}  // namespace flowsculpt::gui
