// FlowSculpt — what the VTK XML writers (.vtu, .vtp) share: raw bytes of an array, escaped
// attribute text. Internal to engine/io.
#pragma once

#include <string>
#include <vector>

namespace flowsculpt::vtkxml {

template <typename T>
std::string asBytes(const std::vector<T>& v) {
    return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

inline std::string xmlEscape(const std::string& s) {
    std::string o;
    for (char c : s) {
        if (c == '"')
            o += "&quot;";
        else if (c == '<')
            o += "&lt;";
        else if (c == '&')
            o += "&amp;";
        else
            o += c;
    }
    return o;
}

}  // namespace flowsculpt::vtkxml
