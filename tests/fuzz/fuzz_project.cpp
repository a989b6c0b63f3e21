// Fuzz target: the application's project files and their saved flow solutions (binary).
#include "FuzzInput.h"
#include "app/gui/Project.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace flowsculpt;
    const std::string project = fuzz::writeInput(data, size, "fuzz.fsproj");
    fuzz::expectCleanRefusal([&] { gui::readProject(project); });
    const std::string solution = fuzz::writeInput(data, size, "fuzz.fsproj.solution");
    fuzz::expectCleanRefusal([&] { gui::readFlowSolution(solution); });
    return 0;
}
