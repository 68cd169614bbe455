// The README's field table is generated from the one field table of engine/io: it must be current.
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "engine/io/documents.hpp"

TEST(Readme, FieldTableIsCurrent) {
  std::ifstream in(std::string(GAITSYNTH_SOURCE_DIR) + "/README.md");
  ASSERT_TRUE(in) << "README.md not found";
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_NE(text.str().find(gaitsynth::io::field_table_markdown()), std::string::npos)
      << "regenerate the README table from io::field_table_markdown()";
}
