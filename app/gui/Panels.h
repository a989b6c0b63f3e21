// FlowSculpt viewer — the Dear ImGui panels: menus, sculpt tools, edit list, messages, status,
// progress, and the viewport overlays (brush cursor, tool handle, axis triad, colour legend).
#pragma once

#include "app/gui/FileDialog.h"

namespace flowsculpt::gui {

class Viewer;

struct PanelState {
    FileDialog dialog;
    bool showHelp = false;
    bool quit = false;
    double frameMs = 0;
    int figure = 0;  ///< the figure of merit the history plot shows
};

void drawPanels(Viewer& v, PanelState& state);

}  // namespace flowsculpt::gui
