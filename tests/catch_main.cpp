// The Catch2 main, compiled once and linked into every test binary.
// FLOWSCULPT_TEST_THREADS=N caps TBB's parallelism for the whole run: the ThreadSanitizer job
// sets 1, because TBB's own synchronisation is not instrumented and its worker threads would
// show as races; with 1 the parallel loops run on the thread that calls them, and the threads
// that remain are ours (the flow worker, the background jobs, the morph worker).
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>
#include <tbb/global_control.h>

#include <cstdlib>
#include <memory>

int main(int argc, char* argv[]) {
    std::unique_ptr<tbb::global_control> threadLimit;
    if (const char* env = std::getenv("FLOWSCULPT_TEST_THREADS"))
        if (std::atoi(env) > 0)
            threadLimit = std::make_unique<tbb::global_control>(
                tbb::global_control::max_allowed_parallelism, std::size_t(std::atoi(env)));
    return Catch::Session().run(argc, argv);
}
