// SPDX-License-Identifier: BSD-3-Clause
#include <cmath>
#include <limits>
#include <stdexcept>

#include <catch2/catch.hpp>
#include <opencv2/core.hpp>

#include "undergrowth/baselines.hpp"
#include "undergrowth/traits/opencv.hpp"

static_assert(undergrowth::traits::is_point_source_v<undergrowth::OpenCvPointImage>);

TEMPLATE_TEST_CASE("An OpenCV point image skips invalid pixels",
                   "[traits][opencv]",
                   float,
                   double) {
  using Vec = cv::Vec<TestType, 3>;
  cv::Mat image(2, 3, cv::traits::Type<Vec>::value, cv::Scalar(0, 0, 0));
  const auto nan = std::numeric_limits<TestType>::quiet_NaN();
  image.at<Vec>(0, 0) = Vec(1, 2, 3);
  image.at<Vec>(0, 1) = Vec(nan, 0, 5);  // non-finite: skipped
  image.at<Vec>(0, 2) = Vec(4, 5, 6);
  image.at<Vec>(1, 0) = Vec(0, 0, 10000);  // reprojectImageTo3D's missing value: skipped
  image.at<Vec>(1, 1) = Vec(7, 8, 9);
  image.at<Vec>(1, 2) = Vec(0, std::numeric_limits<TestType>::infinity(), 1);  // skipped
  const undergrowth::OpenCvPointImage points(image);
  REQUIRE(undergrowth::traits::size(points) == 3);
  CHECK(undergrowth::traits::point(points, 0).isApprox(Eigen::Vector3d(1, 2, 3)));
  CHECK(undergrowth::traits::point(points, 1).isApprox(Eigen::Vector3d(4, 5, 6)));
  CHECK(undergrowth::traits::point(points, 2).isApprox(Eigen::Vector3d(7, 8, 9)));
}

TEST_CASE("An OpenCV point image feeds a library algorithm", "[traits][opencv]") {
  cv::Mat image(1, 2, CV_32FC3);
  image.at<cv::Vec3f>(0, 0) = cv::Vec3f(0.5F, 0.5F, 1.F);
  image.at<cv::Vec3f>(0, 1) = cv::Vec3f(0.5F, 0.5F, 3.F);
  undergrowth::GridGeometry g;
  g.resolution = 1.0;
  g.cols = 1;
  g.rows = 1;
  undergrowth::BaselineAccumulator acc(g);
  CHECK(acc.insert(undergrowth::OpenCvPointImage(image)) == 2);
  CHECK(acc.maps().mean(0, 0) == Approx(2.0));
}

TEST_CASE("An OpenCV image of the wrong type is rejected", "[traits][opencv]") {
  CHECK_THROWS_AS(undergrowth::OpenCvPointImage(cv::Mat(2, 2, CV_8UC3)), std::invalid_argument);
  CHECK_THROWS_AS(undergrowth::OpenCvPointImage(cv::Mat(2, 2, CV_32FC1)), std::invalid_argument);
}
