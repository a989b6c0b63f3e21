// FlowSculpt viewer — OpenGL 3.3 core implementation of the Renderer (the only GL user
// besides Dear ImGui's own backend). Needs a current context; `offscreen` renders into a
// framebuffer object of the frame's size (headless rendering, screenshots).
#pragma once

#include "app/render/Renderer.h"

#include <memory>

namespace flowsculpt::render {

class GlRenderer : public Renderer {
public:
    explicit GlRenderer(bool offscreen = false);
    ~GlRenderer() override;
    void setChunk(std::int64_t key, const SurfaceBatch& batch) override;
    void removeChunk(std::int64_t key) override;
    void setChunkScalars(std::int64_t key, const std::vector<float>& scalars) override;
    void clearChunks() override;
    void setOverlay(const OverlayMesh* overlay) override;
    void setSlice(const SliceImage& slice) override;
    void setLines(int layer, const LineSet* lines) override;
    void render(const FrameParams& params) override;
    std::vector<std::uint8_t> readPixels(int width, int height) override;
    std::vector<std::uint8_t> renderToImage(const FrameParams& params) override;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// The shader sources embedded at build time (file name -> text).
const std::map<std::string, std::string>& embeddedShaders();

}  // namespace flowsculpt::render
