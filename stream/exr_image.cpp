#include "stream/exr_image.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfStringAttribute.h>

#include <exception>

namespace skinbank::stream {

void write_exr_float(const std::filesystem::path& path, std::uint32_t width, std::uint32_t height,
                     std::span<const float> values, std::span<const ExrAttribute> attributes) {
  if (width == 0 || height == 0 || values.size() != std::size_t(width) * height)
    throw InvalidInput("write_exr_float: " + path.string() + ": value buffer does not match " +
                       std::to_string(width) + "x" + std::to_string(height));
  const auto partial = std::filesystem::path(path.string() + ".partial");
  try {
    Imf::Header header(static_cast<int>(width), static_cast<int>(height));
    header.compression() = Imf::ZIP_COMPRESSION;
    header.channels().insert("Y", Imf::Channel(Imf::FLOAT));
    for (const auto& [key, text] : attributes) header.insert(key, Imf::StringAttribute(text));
    Imf::OutputFile file(partial.c_str(), header);
    Imf::FrameBuffer frame;
    frame.insert("Y", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(const_cast<float*>(values.data())),
                                 sizeof(float), sizeof(float) * width));
    file.setFrameBuffer(frame);
    file.writePixels(int(height));
  } catch (const std::exception& e) {
    std::error_code ec;
    std::filesystem::remove(partial, ec);
    throw FormatError(path.string(), std::string("OpenEXR write failed: ") + e.what());
  }
  std::filesystem::rename(partial, path);
}

ExrFloatImage read_exr_float(const std::filesystem::path& path) {
  ExrFloatImage out;
  try {
    Imf::InputFile file(path.c_str());
    const Imath::Box2i window = file.header().dataWindow();
    const std::int64_t w = std::int64_t(window.max.x) - window.min.x + 1,
                       h = std::int64_t(window.max.y) - window.min.y + 1;
    if (w <= 0 || h <= 0 || w * h > (std::int64_t(1) << 30))
      throw FormatError(path.string(), "bad image size");
    if (!file.header().channels().findChannel("Y")) throw FormatError(path.string(), "no channel Y");
    out.width = std::uint32_t(w);
    out.height = std::uint32_t(h);
    out.values.resize(std::size_t(w * h));
    Imf::FrameBuffer frame;
    char* origin =
        reinterpret_cast<char*>(out.values.data()) -
        (std::ptrdiff_t(window.min.x) + std::ptrdiff_t(window.min.y) * w) * std::ptrdiff_t(sizeof(float));
    frame.insert("Y", Imf::Slice(Imf::FLOAT, origin, sizeof(float), sizeof(float) * std::size_t(w)));
    file.setFrameBuffer(frame);
    file.readPixels(window.min.y, window.max.y);
    for (auto it = file.header().begin(); it != file.header().end(); ++it)
      if (const auto* s = dynamic_cast<const Imf::StringAttribute*>(&it.attribute()))
        out.attributes.emplace_back(it.name(), s->value());
  } catch (const FormatError&) {
    throw;
  } catch (const std::exception& e) {
    throw FormatError(path.string(), std::string("OpenEXR read failed: ") + e.what());
  }
  return out;
}

}  // namespace skinbank::stream
