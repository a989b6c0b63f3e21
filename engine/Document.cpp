#include "engine/Document.h"

#include "engine/Error.h"
#include "engine/Progress.h"

#include <filesystem>

namespace flowsculpt {

/// What is needed to go back from after edit i to before it: a local patch when the edit
/// is local, else a full copy. Either may be dropped for memory (then: replay).
struct Document::UndoRecord {
    std::unique_ptr<LevelSetPatch> patch;
    std::unique_ptr<LevelSet> full;
    Aabb region;  ///< empty when global
    std::uint64_t bytes() const {
        return (patch ? patch->memoryBytes() : 0) + (full ? full->memoryBytes() : 0);
    }
};

Document::Document() = default;
Document::~Document() = default;
Document::Document(Document&&) noexcept = default;
Document& Document::operator=(Document&&) noexcept = default;

void Document::setBase(const TriMesh& surface, double voxelSize, const std::string& sourcePath, Progress* progress) {
    repair_ = RepairReport{};
    LevelSet ls = LevelSet::fromSurface(surface, voxelSize, {}, progress, &repair_);
    const RepairReport keep = repair_;
    setBase(std::move(ls), sourcePath);
    repair_ = keep;
}

void Document::loadBase(const std::string& path, double voxelSize, Progress* progress) {
    RepairReport readReport;
    progress::stage(progress, "read surface");
    TriMesh surface = readSurface(path, &readReport);
    if (!(voxelSize > 0)) voxelSize = defaultVoxelSize(surface.bounds());
    setBase(surface, voxelSize, path, progress);
    // Merge the reader's counts into the repair report.
    repair_.trianglesRead = readReport.trianglesRead;
    repair_.verticesRead = readReport.verticesRead;
    repair_.verticesWelded += readReport.verticesWelded;
    repair_.degenerateRemoved += readReport.degenerateRemoved;
    if (baseDirectory.empty()) baseDirectory = std::filesystem::path(path).parent_path().string();
}

void Document::setBase(LevelSet levelSet, const std::string& sourcePath) {
    base_ = std::move(levelSet);
    current_ = base_;
    edits_.clear();
    undo_.clear();
    applied_ = 0;
    sourcePath_ = sourcePath;
    repair_ = RepairReport{};
    lastChange_ = Aabb{};
    ++version_;
}

LevelSet Document::buildSurfaceTool(const Tool& tool, Progress* progress) {
    std::filesystem::path p(tool.file);
    if (p.is_relative() && !baseDirectory.empty()) p = std::filesystem::path(baseDirectory) / p;
    const std::string key = p.lexically_normal().string();
    auto it = surfaceCache_.find(key);
    if (it == surfaceCache_.end()) it = surfaceCache_.emplace(key, readSurface(key)).first;
    TriMesh placed = it->second;
    const Mat3 r = rotationXYZDegrees(tool.angles);
    for (Vec3& v : placed.vertices) v = r * v + tool.center;
    return LevelSet::fromSurface(placed, current_.voxelSize(), {}, progress);
}

void Document::applyEdit(LevelSet& target, const Edit& edit, Progress* progress, Aabb* changed) {
    if (target.empty()) throw Error("no geometry loaded: load a surface before editing");
    Aabb region;  // empty = global
    if (const Tool* tool = std::get_if<Tool>(&edit)) {
        tool->validate("edit");
        if (tool->shape == ToolShape::Surface) {
            LevelSet toolSet = buildSurfaceTool(*tool, progress);
            if (tool->operation != ToolOperation::Intersect) {
                region = toolSet.bounds().padded(tool->blend + target.halfWidth() + 2 * target.voxelSize());
            }
            target.combine(toolSet, tool->operation, tool->blend);
        } else {
            if (tool->operation != ToolOperation::Intersect) region = target.influence(*tool);
            target.apply(*tool);
        }
    } else if (const OffsetEdit* o = std::get_if<OffsetEdit>(&edit)) {
        target.offset(o->distance);
    } else if (const SmoothEdit* s = std::get_if<SmoothEdit>(&edit)) {
        if (s->radius > 0) region = Aabb{s->center - Vec3{s->radius, s->radius, s->radius},
                                         s->center + Vec3{s->radius, s->radius, s->radius}}
                                        .padded(2 * target.voxelSize());
        target.smooth(s->iterations, s->center, s->radius);
    }
    if (changed) *changed = region;
}

void Document::push(const Edit& edit, Progress* progress) {
    // Work out the region first so the patch covers exactly what the edit may touch.
    Aabb region;
    if (const Tool* tool = std::get_if<Tool>(&edit)) {
        tool->validate("edit");
        if (tool->operation != ToolOperation::Intersect && tool->shape != ToolShape::Surface)
            region = current_.influence(*tool);
    } else if (const SmoothEdit* s = std::get_if<SmoothEdit>(&edit)) {
        if (s->radius > 0) region = Aabb{s->center - Vec3{s->radius, s->radius, s->radius},
                                         s->center + Vec3{s->radius, s->radius, s->radius}}
                                        .padded(2 * current_.voxelSize());
    }
    auto record = std::make_unique<UndoRecord>();
    if (!region.empty()) {
        record->patch = std::make_unique<LevelSetPatch>(current_.capture(region));
        record->region = region;
    } else {
        record->full = std::make_unique<LevelSet>(current_);  // surface tools land here too
    }
    Aabb changed;
    applyEdit(current_, edit, progress, &changed);  // throws: nothing was changed
    edits_.resize(applied_);
    undo_.resize(applied_);
    edits_.push_back(edit);
    undo_.push_back(std::move(record));
    ++applied_;
    lastChange_ = changed;
    ++version_;
    trimUndoRecords();
}

void Document::pushAll(const std::vector<Edit>& edits, Progress* progress) {
    for (std::size_t i = 0; i < edits.size(); ++i) {
        progress::stage(progress, "edit " + std::to_string(i + 1) + " of " + std::to_string(edits.size()));
        progress::checkCancelled(progress);
        push(edits[i], progress);
    }
}

bool Document::undo() {
    if (!canUndo()) return false;
    UndoRecord* record = undo_[applied_ - 1].get();
    if (record && record->patch) {
        current_.restore(*record->patch);
        lastChange_ = record->region;
    } else if (record && record->full) {
        current_ = *record->full;
        lastChange_ = Aabb{};
    } else {
        replayTo(applied_ - 1, nullptr);
        ++version_;
        return true;
    }
    --applied_;
    ++version_;
    return true;
}

bool Document::redo(Progress* progress) {
    if (!canRedo()) return false;
    // Re-applying is deterministic, so redo gives the same voxels as the first time.
    auto record = std::make_unique<UndoRecord>();
    const Edit& edit = edits_[applied_];
    Aabb region;
    if (const Tool* tool = std::get_if<Tool>(&edit); tool && tool->operation != ToolOperation::Intersect &&
                                                     tool->shape != ToolShape::Surface)
        region = current_.influence(*tool);
    if (!region.empty()) {
        record->patch = std::make_unique<LevelSetPatch>(current_.capture(region));
        record->region = region;
    } else {
        record->full = std::make_unique<LevelSet>(current_);
    }
    Aabb changed;
    applyEdit(current_, edit, progress, &changed);
    undo_.resize(applied_);
    undo_.push_back(std::move(record));
    ++applied_;
    lastChange_ = changed;
    ++version_;
    trimUndoRecords();
    return true;
}

void Document::goTo(std::size_t count, Progress* progress) {
    if (count > edits_.size()) count = edits_.size();
    while (applied_ > count) undo();
    while (applied_ < count) redo(progress);
}

void Document::replayTo(std::size_t count, Progress* progress) {
    current_ = base_;
    undo_.clear();
    const std::size_t target = count;
    applied_ = 0;
    for (std::size_t i = 0; i < target; ++i) {
        auto record = std::make_unique<UndoRecord>();  // empty: older states replay again
        applyEdit(current_, edits_[i], progress, nullptr);
        undo_.push_back(std::move(record));
        ++applied_;
    }
    // Only the last state before `target` is needed for the next undo: keep a full copy of it.
    lastChange_ = Aabb{};
}

std::uint64_t Document::undoMemoryBytes() const {
    std::uint64_t bytes = 0;
    for (const auto& r : undo_) bytes += r ? r->bytes() : 0;
    return bytes;
}

void Document::trimUndoRecords() {
    std::uint64_t total = undoMemoryBytes();
    for (std::size_t i = 0; i + 1 < undo_.size() && total > undoBudgetBytes; ++i) {
        if (!undo_[i] || (!undo_[i]->patch && !undo_[i]->full)) continue;
        total -= undo_[i]->bytes();
        undo_[i] = std::make_unique<UndoRecord>();
    }
}

}  // namespace flowsculpt
