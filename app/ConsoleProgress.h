// FlowSculpt CLI — a progress line on stderr for long operations.
#pragma once

#include "engine/core/Progress.h"

#include <chrono>
#include <cstdio>
#include <mutex>
#include <string>

namespace flowsculpt::app {

/// Draws "stage  [#####     ]  42%" on stderr, at most ~10 times a second; silent when
/// stderr is not a terminal unless `always` is set (then one line per stage).
class ConsoleProgress : public Progress {
public:
    explicit ConsoleProgress(bool quiet = false);
    ~ConsoleProgress() override;
    void stage(const std::string& name) override;
    void update(double fraction) override;
    void finish();
    /// True once SIGINT or SIGTERM arrived (see installInterruptHandlers): every long stage
    /// stops at its next check and the command exits without writing further files.
    bool cancelled() const override;

private:
    void draw(double fraction);
    std::mutex mutex_;
    std::string stage_;
    bool tty_ = false;
    bool quiet_ = false;
    bool open_ = false;
    std::chrono::steady_clock::time_point last_{};
};

/// Catches SIGINT and SIGTERM for a CLI run: the first one asks the running stage to stop
/// (outputs are written whole or not at all, by write-then-rename); a second one ends the
/// process at once, as the signal's default would.
void installInterruptHandlers();
/// The signal that interrupted the run, or 0.
int interruptSignal();

}  // namespace flowsculpt::app
