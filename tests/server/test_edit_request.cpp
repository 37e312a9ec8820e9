// The HTTP edit request's own fields ("answer", "drag": server/processing.h) beside the request
// layer's, which are requests/'s and tested there.
#include <gtest/gtest.h>

#include <string>

#include <nlohmann/json.hpp>

#include "lapmesh/error.h"
#include "server/processing.h"

namespace lapmesh::server {
namespace {

using nlohmann::json;

const requests::Limits kLimits{.vertices = 5};
const json kHandles = {{{"vertex", 1}, {"position", {0, 0, 0}}}};

std::string error_of(const json& body) {
  try {
    parse_edit_request(body, kLimits);
  } catch (const ParameterError& e) {
    return e.what();
  }
  return "parsed";
}

TEST(EditRequest, ReadsAnswerAndDragBesideTheEdit) {
  const EditRequest plain = parse_edit_request({{"roi", {1, 2}}, {"handles", kHandles}}, kLimits);
  EXPECT_FALSE(plain.roi_answer);
  EXPECT_FALSE(plain.drag.has_value());
  EXPECT_EQ(plain.spec.roi, (std::vector<int>{1, 2}));
  const EditRequest drag = parse_edit_request(
      {{"method", "arap"}, {"roi", {1}}, {"handles", kHandles}, {"answer", "roi"}, {"drag", "d 1"}},
      kLimits);
  EXPECT_TRUE(drag.roi_answer);
  EXPECT_EQ(drag.drag, "d 1");
  EXPECT_EQ(drag.spec.method, requests::EditMethod::arap);
  // Any method takes them (a stretch ignores the drag).
  EXPECT_TRUE(parse_edit_request({{"method", "stretch"}, {"answer", "roi"}}, kLimits).roi_answer);
}

TEST(EditRequest, RefusesAMalformedAnswerOrDrag) {
  const json edit = {{"roi", {1}}, {"handles", kHandles}};
  auto with = [&](const char* name, const json& value) {
    json body = edit;
    body[name] = value;
    return body;
  };
  EXPECT_EQ(error_of(with("answer", "some")), "\"answer\" must be one of all, roi; got \"some\"");
  for (const json& drag : {json(""), json(std::string(65, 'd')), json("tab\t"), json(3)})
    EXPECT_NE(error_of(with("drag", drag)).find("\"drag\" must be a"), std::string::npos)
        << drag.dump();
  // Listed among the fields an edit takes when another is unknown.
  EXPECT_EQ(error_of({{"method", "stretch"}, {"roi", {1}}}),
            "unknown field \"roi\" for a stretch edit (it takes \"answer\", \"axis\", \"base\", "
            "\"drag\", \"encoding\", \"keep\", \"laplacian\", \"method\", \"positions\", "
            "\"rate\")");
  // A compact encoding is for whole-mesh answers.
  json roi = with("answer", "roi");
  roi["encoding"] = "quantized";
  EXPECT_NE(error_of(roi).find("is for whole-mesh answers"), std::string::npos) << error_of(roi);
}

}  // namespace
}  // namespace lapmesh::server
