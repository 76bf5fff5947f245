// SPDX-License-Identifier: BSD-3-Clause
// Placeholder translation unit; the dataset area fills this library.
namespace undergrowth::apps {}
