#pragma once
// What the bank harnesses do with a (possibly damaged) bank: everything a reader can ask of it, the
// way `info`, `reconstitute` and `render` ask (attributes, template, every row of every dataset,
// correction and two-stage records), and `verify`. Every failure must be a skinbank Error.
#include <algorithm>
#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/json_text.h"
#include "store/bank.h"
#include "store/verify.h"
#include "stream/message_text.h"

namespace skinbank::fuzz {

//! `skinbank info`'s view of a subject: every attribute, the parameters parsed and printed.
inline void show_info(const store::SubjectInfo& i) {
  nlohmann::json params;
  try {
    params = parse_json(i.parameters_json.empty() ? "{}" : i.parameters_json, "parameters");
  } catch (const FormatError& e) {
    params = e.what();
  }
  const nlohmann::json j = {{"id", i.id},
                            {"source_file", i.source_file},
                            {"source_hash", i.source_hash},
                            {"vertices", i.vertex_count},
                            {"rotation", i.to_scan.rotation},
                            {"parameters", params},
                            {"tool_version", i.tool_version},
                            {"created_utc", i.created_utc}};
  (void)stream::printable_message(j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
}

inline void read_subject(store::SubjectReader& reader) {
  const store::SubjectInfo& info = reader.info();
  std::vector<SkinTuple> tuples(4096);
  for (std::uint64_t first = 0; first < info.vertex_count; first += tuples.size()) {
    const auto n = std::min<std::uint64_t>(tuples.size(), info.vertex_count - first);
    reader.read_skin(first, std::span(tuples).first(n));
  }
  std::vector<std::uint32_t> index(4096);
  std::vector<Vec3f> position(4096);
  for (std::uint64_t first = 0; first < reader.unmapped_count(); first += index.size()) {
    const auto n = std::min<std::uint64_t>(index.size(), reader.unmapped_count() - first);
    reader.read_unmapped(first, std::span(index).first(n), std::span(position).first(n));
  }
  std::vector<Tri> faces(4096);
  for (std::uint64_t first = 0; first < info.triangle_count; first += faces.size()) {
    const auto n = std::min<std::uint64_t>(faces.size(), info.triangle_count - first);
    reader.read_faces(first, std::span(faces).first(n));
  }
  reader.read_correction();
  reader.read_two_stage();
}

inline void read_everything(const std::filesystem::path& path) {
  store::Bank bank = store::Bank::open(path, store::OpenMode::ReadOnly);
  try {
    bank.read_template();
  } catch (const Error&) {
  }
  for (const std::string& id : bank.list()) {
    try {
      show_info(bank.info(id));
      bank.base_vertices(id);
      store::SubjectReader reader = bank.open_subject(id);
      read_subject(reader);
    } catch (const Error&) {
    }
  }
}

//! read_everything and verify_bank, each with its errors caught.
inline void read_and_verify(const std::filesystem::path& path) {
  try {
    read_everything(path);
  } catch (const Error&) {
  }
  try {
    store::verify_bank(path);
  } catch (const Error&) {
  }
}

}  // namespace skinbank::fuzz
