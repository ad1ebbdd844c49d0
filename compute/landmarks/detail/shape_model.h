#pragma once
// dlib's 68-point shape model (the ensemble of regression trees of Kazemi & Sullivan 2014), read by
// our own decoder of dlib's serialization and evaluated by dlib's own code.
//
// dlib::deserialize reads the 100 MB model one integer at a time through the stream's virtual calls:
// about 0.8 CPU seconds in every process that finds a face, which a batch build's first adds wait
// for. read_shape_model() decodes the same bytes from a buffer, into the same members
// dlib::shape_predictor holds, and checks what dlib takes on trust (every split's pixels, anchor and
// leaf within its arrays). ShapeModel::operator() computes what dlib::shape_predictor::operator()
// does, on the same members and in the same order of arithmetic, so the points are dlib's bit for bit.
//
// Internal to skinbank_landmarks (and its tests): it includes dlib.
#include <dlib/image_processing/shape_predictor.h>

#include <cstdint>
#include <istream>
#include <string>
#include <vector>

namespace skinbank::landmarks::detail {

struct ShapeModel {
  dlib::matrix<float, 0, 1> initial_shape;
  std::vector<std::vector<dlib::impl::regression_tree>> forests;  //!< one forest per cascade
  std::vector<std::vector<unsigned long>> anchor_idx;             //!< per cascade, per feature pixel
  std::vector<std::vector<dlib::vector<float, 2>>> deltas;        //!< per cascade, per feature pixel

  unsigned long num_parts() const { return static_cast<unsigned long>(initial_shape.size() / 2); }

  //! What dlib::shape_predictor::operator()(img, rect) returns for the same model, computed the same
  //! way but for the order of the memory reads: dlib walks each tree and adds its leaf to the shape
  //! before it walks the next, and waits on memory for both (the model is 65 MB of trees, one leaf in
  //! 16 read). A cascade's pixel values do not change while its trees are walked, so all its trees
  //! are walked first, and their leaves then added in the trees' order, each coordinate's sum in the
  //! same order as dlib's: the same floats.
  template <class Image>
  dlib::full_object_detection operator()(const Image& img, const dlib::rectangle& rect) const {
    dlib::matrix<float, 0, 1> current_shape = initial_shape;
    std::vector<float> feature_pixel_values;
    std::vector<const float*> leaves;
    const long coordinates = current_shape.size();
    for (unsigned long iter = 0; iter < forests.size(); ++iter) {
      dlib::impl::extract_feature_pixel_values(img, rect, current_shape, initial_shape, anchor_idx[iter],
                                               deltas[iter], feature_pixel_values);
      const std::vector<dlib::impl::regression_tree>& forest = forests[iter];
      leaves.resize(forest.size());
      for (std::size_t i = 0; i < forest.size(); ++i) {
        if (i + 16 < forest.size()) {  // the splits and the leaves' headers of the tree 16 on
          const dlib::impl::regression_tree& ahead = forest[i + 16];
          prefetch(ahead.splits.data(), ahead.splits.size());
          prefetch(ahead.leaf_values.data(), ahead.leaf_values.size());
        }
        unsigned long leaf_idx;
        leaves[i] = &forest[i](feature_pixel_values, leaf_idx)(0);
      }
      float* __restrict shape = &current_shape(0);
      for (std::size_t i = 0; i < leaves.size(); ++i) {
        if (i + 16 < leaves.size()) prefetch(leaves[i + 16], std::size_t(coordinates));  // the leaf 16 on
        const float* __restrict leaf = leaves[i];
        for (long k = 0; k < coordinates; ++k) shape[k] += leaf[k];
      }
    }
    const dlib::point_transform_affine tform_to_img = dlib::impl::unnormalizing_tform(rect);
    std::vector<dlib::point> parts(current_shape.size() / 2);
    for (unsigned long i = 0; i < parts.size(); ++i)
      parts[i] = tform_to_img(dlib::impl::location(current_shape, i));
    return dlib::full_object_detection(rect, parts);
  }

 private:
  template <class T>
  static void prefetch(const T* first, std::size_t count) {
    const char* bytes = reinterpret_cast<const char*>(first);
    for (std::size_t at = 0; at < count * sizeof(T); at += 64) __builtin_prefetch(bytes + at);
  }
};

//! A model file's problem: what is wrong, and the byte where it was found.
struct ShapeModelError {
  std::uint64_t byte = 0;
  std::string problem;
};

//! Reads a serialized dlib::shape_predictor (version 1, dlib's binary format) from `in` to its end.
//! \throw ShapeModelError when the bytes are not such a model, the file ends early or goes on after
//! it, or the model's indices point outside its own arrays.
ShapeModel read_shape_model(std::istream& in);

}  // namespace skinbank::landmarks::detail
