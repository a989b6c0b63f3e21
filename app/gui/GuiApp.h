// FlowSculpt — the desktop application window (GLFW + Dear ImGui + OpenGL 3.3).
#pragma once

#include <string>

namespace flowsculpt::gui {

struct GuiOptions {
    std::string file;    ///< surface, case or project to open at start; may be empty
    std::string script;  ///< replay this script and exit
    int width = 1280, height = 720;
};

/// Runs the application; returns the process exit status (a failed script gives 1).
int runGui(const GuiOptions& options);

}  // namespace flowsculpt::gui
