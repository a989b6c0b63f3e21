#include "app/ConsoleProgress.h"

#include <unistd.h>

#include <algorithm>
#include <csignal>

namespace flowsculpt::app {

namespace {
volatile std::sig_atomic_t receivedSignal = 0;

extern "C" void onInterrupt(int signal) {
    if (receivedSignal != 0) {  // the second one: stop now
        std::signal(signal, SIG_DFL);
        std::raise(signal);
        return;
    }
    receivedSignal = signal;
}
}  // namespace

void installInterruptHandlers() {
    std::signal(SIGINT, onInterrupt);
    std::signal(SIGTERM, onInterrupt);
}

int interruptSignal() { return int(receivedSignal); }

bool ConsoleProgress::cancelled() const { return receivedSignal != 0; }

ConsoleProgress::ConsoleProgress(bool quiet) : tty_(::isatty(2) != 0), quiet_(quiet) {}
ConsoleProgress::~ConsoleProgress() { finish(); }

void ConsoleProgress::stage(const std::string& name) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (quiet_) return;
    if (open_ && tty_) std::fputc('\n', stderr);
    stage_ = name;
    open_ = true;
    if (!tty_)
        std::fprintf(stderr, "%s...\n", name.c_str());
    else
        draw(0.0);
}

void ConsoleProgress::update(double fraction) {
    if (quiet_ || !tty_) return;
    std::lock_guard<std::mutex> lock(mutex_);
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    draw(fraction);
}

void ConsoleProgress::draw(double fraction) {
    fraction = std::clamp(fraction, 0.0, 1.0);
    const int width = 30, filled = int(fraction * width + 0.5);
    std::string bar(std::size_t(filled), '#');
    bar.resize(width, ' ');
    std::fprintf(stderr, "\r%-34.34s [%s] %3d%%", stage_.c_str(), bar.c_str(),
                 int(fraction * 100 + 0.5));
    std::fflush(stderr);
}

void ConsoleProgress::finish() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (open_ && tty_ && !quiet_) std::fputc('\n', stderr);
    open_ = false;
}

}  // namespace flowsculpt::app
