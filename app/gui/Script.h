// FlowSculpt viewer — scripted UI sessions (`flowsculpt gui --script FILE`): a text file of input
// events and checks, replayed frame by frame through the same handlers as real input.
//
//   window W H            resize the window          open PATH        open a file (waits)
//   move X Y              mouse to pixel (X, Y)      press|release left|middle|right
//   drag BUTTON X0 Y0 X1 Y1 [STEPS]                  scroll STEPS
//   key [ctrl+][shift+]NAME  (z, y, x, f, p, w, 0, a, d, s, n, t, f12, [, ], enter, escape)
//   mode add|remove|smooth|navigate|tool             brush radius R | brush strength S
//   tool shape|operation|center|radius|length|angles|blend|file VALUE...    apply-tool
//   undo | redo | goto N  slice on|off | slice axis x|y|z | slice position P
//   wait N (frames) | wait-idle                      save-project PATH
//   screenshot PATH (viewport)  window-shot PATH (whole window, panels too)
//   record volume NAME    measure-frames N
//   expect edits N | expect applied N | expect volume NAME | expect volume-differs NAME
//   expect errors N | expect hit | expect flow-iterations N    echo TEXT | quit
//   colour plain|distance|pressure|yplus|shear   slice-field distance|speed|ux|uy|uz|pressure|nut|k|omega
//   flow run|pause|reset   wait-flow N (a field of the current geometry after N iterations)
//   print flow-timing | print messages (those since the last print)
//   mode morph   morph select I J K | delta DX DY DZ | lattice L M N | run | optimise-seconds S
//                | export DIR [fluent,vtu,openfoam] | save-ffd PATH    (open MESH.msh, then open FFD.toml)
//   expect morph-negative N | expect morph-worst-below X | expect morph-moved N
// A failed expect prints the line and makes the session exit with status 1.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace flowsculpt::gui {

class Viewer;

struct ScriptCommand {
    std::vector<std::string> words;
    int line = 0;
};

/// Parses a script; @throws InputError naming the file and line for unknown commands or
/// wrong argument counts (checked before anything runs).
std::vector<ScriptCommand> parseScript(const std::string& text, const std::string& name);

/// Steps a script: each frame, runs commands until one waits for frames or a job.
class ScriptRunner {
public:
    ScriptRunner(std::vector<ScriptCommand> commands, std::string name)
        : commands_(std::move(commands)), name_(std::move(name)) {}
    /// Runs commands for this frame. @param window receives resize requests (w, h) and returns false
    /// @return false when the script has finished (or failed)
    bool step(Viewer& viewer, int& windowWidth, int& windowHeight, bool& resizeRequested);
    bool failed() const { return failed_; }
    /// A whole-window capture the script asked for this frame ("" when none); clears it.
    std::string takeWindowShot() {
        std::string s = windowShot_;
        windowShot_.clear();
        return s;
    }
    /// Frame time samples requested by measure-frames (seconds), filled by the caller's loop.
    void frameTime(double seconds);

private:
    bool run(const ScriptCommand& c, Viewer& v, int& w, int& h, bool& resize);
    void fail(const ScriptCommand& c, const std::string& what);

public:
    /// True while a `wait-flow` is pending: the session is an idle user then.
    bool waitingForFlow() const { return waitFlow_ > 0; }

private:
    std::vector<ScriptCommand> commands_;
    std::string name_;
    std::size_t next_ = 0;
    int waitFrames_ = 0;
    bool waitIdle_ = false;
    bool failed_ = false;
    std::map<std::string, double> recorded_;
    // Pending drag: remaining interpolated moves.
    struct Drag {
        int button = 0;
        double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
        int steps = 0, done = -1;
    } drag_;
    int measureLeft_ = 0;
    int waitFlow_ = 0;
    std::string windowShot_;
    std::vector<double> frameTimes_;
    std::size_t printedMessages_ = 0;
};

}  // namespace flowsculpt::gui
