// stream/message_text.h: messages stay one printable line of bounded length.
#include "stream/message_text.h"

#include <gtest/gtest.h>

namespace skinbank::stream {
namespace {

TEST(MessageText, PrintableTextAndUtf8AreKept) {
  EXPECT_EQ(printable_message("bank.h5: no such file"), "bank.h5: no such file");
  EXPECT_EQ(printable_message("µm ünïcödé 顔"), "µm ünïcödé 顔");
}

TEST(MessageText, ControlBytesAndInvalidUtf8AreEscaped) {
  EXPECT_EQ(printable_message("a\nb\tc\x01\x1b[31m\x7f"), "a\\nb\\tc\\x01\\x1b[31m\\x7f");
  EXPECT_EQ(printable_message("\xff\xfe"), "\\xff\\xfe");
  EXPECT_EQ(printable_message("\xc3"), "\\xc3");                    // truncated sequence
  EXPECT_EQ(printable_message("\xc0\xaf"), "\\xc0\\xaf");           // overlong '/'
  EXPECT_EQ(printable_message("\xed\xa0\x80"), "\\xed\\xa0\\x80");  // surrogate
  EXPECT_EQ(printable_message(std::string("a\0b", 3)), "a\\x00b");
}

TEST(MessageText, LongTextKeepsItsStartAndEnd) {
  const std::string text = "name " + std::string(50'000'000, 'n') + ": the problem";
  const std::string m = printable_message(text);
  EXPECT_LE(m.size(), 1100u);
  EXPECT_EQ(m.rfind("name nnn", 0), 0u);
  EXPECT_TRUE(m.ends_with("nnn: the problem")) << m;
  EXPECT_NE(m.find(" bytes cut ...] "), std::string::npos);
  // Escaping that makes a short text long also ends in a cut.
  const std::string binary(900, '\x01');
  EXPECT_LE(printable_message(binary).size(), 1100u);
  // A cut never splits a UTF-8 character.
  std::string wide;
  for (int i = 0; i < 1000; ++i) wide += "顔";
  const std::string w = printable_message(wide);
  EXPECT_EQ(w.find("\\x"), std::string::npos) << w;
}

}  // namespace
}  // namespace skinbank::stream
