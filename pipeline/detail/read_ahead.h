#pragma once
// Reading overlapped with a serial consumer: the next chunk is read while the previous one is used.
#include <tbb/parallel_pipeline.h>

#include <memory>

namespace skinbank::pipeline {

//! Calls read(chunk) on fresh chunks until it returns false, and use(chunk) on each read chunk in
//! order; both stages are serial, two chunks are in flight (a two-token TBB pipeline).
template <class Chunk, class Read, class Use>
void read_ahead(Read read, Use use) {
  tbb::parallel_pipeline(
      2, tbb::make_filter<void, std::shared_ptr<Chunk>>(tbb::filter_mode::serial_in_order,
                                                        [&](tbb::flow_control& fc) -> std::shared_ptr<Chunk> {
                                                          auto chunk = std::make_shared<Chunk>();
                                                          if (!read(*chunk)) {
                                                            fc.stop();
                                                            return nullptr;
                                                          }
                                                          return chunk;
                                                        }) &
             tbb::make_filter<std::shared_ptr<Chunk>, void>(
                 tbb::filter_mode::serial_in_order, [&](std::shared_ptr<Chunk> chunk) { use(*chunk); }));
}

}  // namespace skinbank::pipeline
