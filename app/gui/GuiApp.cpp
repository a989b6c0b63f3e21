// The window: GLFW events -> Dear ImGui first, then the Viewer; one frame = update, scene,
// panels. With --script the same handlers are fed from the script.
#include "app/gui/GuiApp.h"

#include "app/gui/Autosave.h"

#include "app/gui/Panels.h"
#include "app/gui/Script.h"
#include "app/gui/Viewer.h"
#include "app/render/GlRenderer.h"
#include "app/render/Png.h"
#include "engine/core/AtomicFile.h"
#include "engine/core/Error.h"

#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_opengl3.h>

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>

namespace flowsculpt::gui {

namespace {

struct AppContext {
    Viewer* viewer = nullptr;
    bool scripted = false;
    std::chrono::steady_clock::time_point lastInput = std::chrono::steady_clock::now();
};

Modifiers modsOf(int mods) {
    return {(mods & GLFW_MOD_CONTROL) != 0, (mods & GLFW_MOD_SHIFT) != 0,
            (mods & GLFW_MOD_ALT) != 0};
}

Key keyOf(int key) {
    switch (key) {
    case GLFW_KEY_A: return Key::A;
    case GLFW_KEY_D: return Key::D;
    case GLFW_KEY_F: return Key::F;
    case GLFW_KEY_M: return Key::M;
    case GLFW_KEY_N: return Key::N;
    case GLFW_KEY_P: return Key::P;
    case GLFW_KEY_S: return Key::S;
    case GLFW_KEY_T: return Key::T;
    case GLFW_KEY_W: return Key::W;
    case GLFW_KEY_X: return Key::X;
    case GLFW_KEY_Y: return Key::Y;
    case GLFW_KEY_Z: return Key::Z;
    case GLFW_KEY_0:
    case GLFW_KEY_KP_0: return Key::Zero;
    case GLFW_KEY_LEFT_BRACKET: return Key::LeftBracket;
    case GLFW_KEY_RIGHT_BRACKET: return Key::RightBracket;
    case GLFW_KEY_F12: return Key::F12;
    case GLFW_KEY_ESCAPE: return Key::Escape;
    case GLFW_KEY_ENTER:
    case GLFW_KEY_KP_ENTER: return Key::Enter;
    case GLFW_KEY_DELETE: return Key::Delete;
    default: return Key::None;
    }
}

AppContext& context(GLFWwindow* w) {
    auto& ctx = *static_cast<AppContext*>(glfwGetWindowUserPointer(w));
    ctx.lastInput = std::chrono::steady_clock::now();  // every callback is input: draw for a while
    return ctx;
}

void onCursor(GLFWwindow* w, double x, double y) {
    if (context(w).scripted) return;  // the script owns the pointer
    if (!ImGui::GetIO().WantCaptureMouse) context(w).viewer->mouseMove(x, y);
}
void onButton(GLFWwindow* w, int button, int action, int mods) {
    ImGui_ImplGlfw_MouseButtonCallback(w, button, action, mods);
    if (context(w).scripted) return;
    const bool pressed = action == GLFW_PRESS;
    if (pressed && ImGui::GetIO().WantCaptureMouse) return;
    const MouseButton b = button == GLFW_MOUSE_BUTTON_MIDDLE  ? MouseButton::Middle
                          : button == GLFW_MOUSE_BUTTON_RIGHT ? MouseButton::Right
                                                              : MouseButton::Left;
    context(w).viewer->mouseButton(b, pressed, modsOf(mods));
}
void onScroll(GLFWwindow* w, double dx, double dy) {
    ImGui_ImplGlfw_ScrollCallback(w, dx, dy);
    if (context(w).scripted || ImGui::GetIO().WantCaptureMouse) return;
    const bool ctrl = glfwGetKey(w, GLFW_KEY_LEFT_CONTROL) == GLFW_PRESS ||
                      glfwGetKey(w, GLFW_KEY_RIGHT_CONTROL) == GLFW_PRESS;
    context(w).viewer->scroll(dy, {ctrl, false, false});
}
void onKey(GLFWwindow* w, int key, int scancode, int action, int mods) {
    ImGui_ImplGlfw_KeyCallback(w, key, scancode, action, mods);
    if (context(w).scripted || action == GLFW_RELEASE || ImGui::GetIO().WantCaptureKeyboard) return;
    const Key k = keyOf(key);
    if (k != Key::None) context(w).viewer->key(k, modsOf(mods));
}
void onChar(GLFWwindow* w, unsigned int c) { ImGui_ImplGlfw_CharCallback(w, c); }
void onDrop(GLFWwindow* w, int count, const char** paths) {
    for (int i = 0; i < count; ++i) context(w).viewer->open(paths[i]);
}
void onError(int code, const char* text) {
    std::fprintf(stderr, "GLFW error %d: %s\n", code, text);
}

}  // namespace

int runGui(const GuiOptions& options) {
    glfwSetErrorCallback(onError);
    if (!glfwInit())
        throw Error("cannot initialise GLFW: no display? (use `flowsculpt render` or xvfb-run for "
                    "headless work)");
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GL_TRUE);
    GLFWwindow* window =
        glfwCreateWindow(options.width, options.height, "FlowSculpt", nullptr, nullptr);
    if (!window) {
        glfwTerminate();
        throw Error("cannot create an OpenGL 3.3 window");
    }
    glfwMakeContextCurrent(window);
    glfwSwapInterval(options.script.empty() ? 1 : 0);

    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGui::GetIO().IniFilename =
        nullptr;  // the layout is ours, not a file in the working directory
    ImGui::StyleColorsDark();
    ImGui::GetStyle().WindowRounding = 4.0f;
    ImGui_ImplGlfw_InitForOpenGL(window, false);
    ImGui_ImplOpenGL3_Init("#version 330 core");

    int status = 0;
    {
        render::GlRenderer renderer;
        Viewer viewer(&renderer);
        AppContext ctx{&viewer, !options.script.empty()};
        glfwSetWindowUserPointer(window, &ctx);
        glfwSetCursorPosCallback(window, onCursor);
        glfwSetMouseButtonCallback(window, onButton);
        glfwSetScrollCallback(window, onScroll);
        glfwSetKeyCallback(window, onKey);
        glfwSetCharCallback(window, onChar);
        glfwSetDropCallback(window, onDrop);

        std::unique_ptr<ScriptRunner> script;
        if (!options.script.empty())
            script = std::make_unique<ScriptRunner>(
                parseScript(readFileBytes(options.script), options.script), options.script);
        if (!options.file.empty()) viewer.open(options.file, script != nullptr);

        glfwSetWindowRefreshCallback(window, [](GLFWwindow* w) { context(w); });
        glfwSetWindowSizeCallback(window, [](GLFWwindow* w, int, int) { context(w); });

        PanelState panels;
        // Autosave, and recovery of what a crash left. Scripted sessions (the tests) autosave
        // only where FLOWSCULPT_AUTOSAVE_DIR says, and are never asked to recover.
        const std::string autosaveDir = autosaveDirectory();
        if (!autosaveDir.empty() && (!script || std::getenv("FLOWSCULPT_AUTOSAVE_DIR")))
            viewer.autosavePath = autosavePathFor(autosaveDir, long(::getpid()));
        if (!script) panels.recoverable = recoverableAutosaves(autosaveDir);
        auto last = std::chrono::steady_clock::now();
        double smoothed = 0;
        while (!glfwWindowShouldClose(window) && !panels.quit) {
            // Draw on demand: with no input for half a second, nothing to show from the flow
            // worker or a background job, the window sleeps in the event queue instead of
            // redrawing, so the solver gets the cores (a scripted session idles the same way
            // while it waits for the flow).
            const auto sinceInput = std::chrono::steady_clock::now() - ctx.lastInput;
            const bool mayIdle = !script || script->waitingForFlow();
            // Someone is working in the window: the solver steps aside to one thread.
            if (viewer.flow())
                viewer.flow()->setInteractive(!mayIdle ||
                                              sinceInput < std::chrono::milliseconds(500));
            if (mayIdle && sinceInput > std::chrono::milliseconds(500) && !viewer.needsFrame()) {
                glfwWaitEventsTimeout(0.05);
                viewer.autosaveIfDue();
                if (script) {
                    int w = 0, h = 0;
                    glfwGetFramebufferSize(window, &w, &h);
                    bool resize = false;
                    if (!script->step(viewer, w, h, resize)) {
                        status = script->failed() ? 1 : 0;
                        break;
                    }
                }
                last = std::chrono::steady_clock::now();
                continue;
            }
            glfwPollEvents();
            int fw = 0, fh = 0;
            glfwGetFramebufferSize(window, &fw, &fh);
            viewer.resize(fw, fh);
            if (script) {
                int w = fw, h = fh;
                bool resize = false;
                const bool more = script->step(viewer, w, h, resize);
                if (resize) glfwSetWindowSize(window, w, h);
                if (!more) {
                    status = script->failed() ? 1 : 0;
                    break;
                }
            }
            viewer.update();
            viewer.render();
            ImGui_ImplOpenGL3_NewFrame();
            ImGui_ImplGlfw_NewFrame();
            ImGui::NewFrame();
            drawPanels(viewer, panels);
            ImGui::Render();
            ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
            if (script) {
                const std::string shot = script->takeWindowShot();
                if (!shot.empty()) {
                    try {
                        render::writePng(shot, fw, fh, renderer.readPixels(fw, fh));
                        viewer.info("wrote " + shot);
                    } catch (const std::exception& e) {
                        viewer.error(e.what());
                    }
                }
            }
            glfwSwapBuffers(window);
            const auto now = std::chrono::steady_clock::now();
            const double dt = std::chrono::duration<double>(now - last).count();
            last = now;
            smoothed = smoothed == 0 ? dt : 0.9 * smoothed + 0.1 * dt;
            panels.frameMs = 1e3 * smoothed;
            viewer.lastFrameSeconds = dt;
            if (script) script->frameTime(dt);
        }
        viewer.waitForJob();
        // A clean close: nothing to recover next time.
        if (!viewer.autosavePath.empty()) removeAutosave(viewer.autosavePath);
        for (const std::string& r : panels.recovered) removeAutosave(r);
        for (const Message& m : viewer.messages)
            if (m.level == Message::Level::Error)
                std::fprintf(stderr, "flowsculpt: %s\n", m.text.c_str());
    }
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
    glfwDestroyWindow(window);
    glfwTerminate();
    return status;
}

}  // namespace flowsculpt::gui
