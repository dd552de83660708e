// Mesh files: what our writers produce Assimp reads back to the same closed surface (welded: STL repeats corners),
// hand-written files of each format give the known solid, and broken files fail naming the file.
#include "eti/geometry/mesh_io.hpp"

#include <gtest/gtest.h>

#include "eti/common/error.hpp"
#include "eti/geometry/mesh_builders.hpp"
#include "eti/geometry/mesh_check.hpp"

namespace eti::geometry {
namespace {
constexpr const char* kTetrahedronStl =
    "solid tet\n"
    " facet normal 0 0 -1\n  outer loop\n   vertex 0 0 0\n   vertex 0 1 0\n   vertex 1 0 0\n  endloop\n endfacet\n"
    " facet normal 0 -1 0\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 0 1\n  endloop\n endfacet\n"
    " facet normal -1 0 0\n  outer loop\n   vertex 0 0 0\n   vertex 0 0 1\n   vertex 0 1 0\n  endloop\n endfacet\n"
    " facet normal 1 1 1\n  outer loop\n   vertex 1 0 0\n   vertex 0 1 0\n   vertex 0 0 1\n  endloop\n endfacet\n"
    "endsolid tet\n";

TEST(MeshFiles, AsciiStlTetrahedronIsWeldedToFourCornersAndEnclosesOneSixth) {
  const MeshData mesh = read_mesh(kTetrahedronStl, MeshFormat::stl, "tet.stl");
  EXPECT_EQ(mesh.vertices.size(), 4u) << "12 corners in the file, 4 distinct";
  EXPECT_EQ(mesh.triangles.size(), 4u);
  const MeshCheck check = check_mesh(mesh);
  EXPECT_TRUE(check.watertight());
  EXPECT_NEAR(check.volume_m3, 1.0 / 6.0, 1e-15);
}

TEST(MeshFiles, ObjQuadsAreTriangulatedIntoAClosedUnitCube) {
  const std::string cube =
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
      "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
  const MeshData mesh = read_mesh(cube, MeshFormat::obj, "cube.obj");
  EXPECT_EQ(mesh.vertices.size(), 8u);
  EXPECT_EQ(mesh.triangles.size(), 12u);
  const MeshCheck check = check_mesh(mesh);
  EXPECT_TRUE(check.watertight());
  EXPECT_NEAR(check.volume_m3, 1.0, 1e-15);
  EXPECT_NEAR(check.area_m2, 6.0, 1e-15);
}

TEST(MeshFiles, EachWrittenFormatReadsBackToTheSameSurface) {
  const MeshData sphere = make_icosphere(0.01, 3);  // 642 vertices, 1280 triangles
  const MeshCheck original = check_mesh(sphere);
  for (const MeshFormat format : {MeshFormat::stl, MeshFormat::ply, MeshFormat::obj}) {
    SCOPED_TRACE(std::string(mesh_format_name(format)));
    const MeshData back = read_mesh(write_mesh(sphere, format), format, "sphere");
    ASSERT_EQ(back.vertices.size(), sphere.vertices.size());
    ASSERT_EQ(back.triangles.size(), sphere.triangles.size());
    const MeshCheck check = check_mesh(back);
    EXPECT_TRUE(check.watertight());
    // Assimp keeps single precision; STL stores nothing finer either.
    EXPECT_NEAR(check.volume_m3 / original.volume_m3, 1.0, 1e-6);
    double worst = 0.0;
    for (std::size_t t = 0; t < sphere.triangles.size(); ++t)
      for (int c = 0; c < 3; ++c)
        worst = std::max(worst, (back.vertices[static_cast<std::size_t>(back.triangles[t][c])] -
                                 sphere.vertices[static_cast<std::size_t>(sphere.triangles[t][c])])
                                    .norm());
    EXPECT_LT(worst, 1e-9) << "corner by corner, in the same order";
  }
}

TEST(MeshFiles, FormatIsFoundFromANameOrAnExtension) {
  EXPECT_EQ(mesh_format_from_name("Tongue.STL"), MeshFormat::stl);
  EXPECT_EQ(mesh_format_from_name("ply"), MeshFormat::ply);
  EXPECT_EQ(mesh_format_from_name("/data/seg/mandible.obj"), MeshFormat::obj);
  EXPECT_FALSE(mesh_format_from_name("mandible.vtk").has_value());
}

TEST(MeshFiles, BrokenFilesFailNamingTheFile) {
  const auto message = [](std::string_view bytes, MeshFormat format) {
    try {
      read_mesh(bytes, format, "seg/tongue.x");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("", MeshFormat::stl).find("seg/tongue.x: the mesh file is empty"), std::string::npos);
  EXPECT_NE(message("not a mesh at all", MeshFormat::stl).find("seg/tongue.x: not a readable stl mesh"),
            std::string::npos);
  EXPECT_NE(message("v 0 0 0\nv 1 0 0\nl 1 2\n", MeshFormat::obj).find("line primitives"), std::string::npos);
  EXPECT_NE(message("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
                    "end_header\n0 0 0\n",
                    MeshFormat::ply)
                .find("seg/tongue.x"),
            std::string::npos);
}

// The message of read_mesh's error, or "no error".
std::string read_error(std::string_view bytes, MeshFormat format, std::string_view origin) {
  try {
    read_mesh(bytes, format, origin);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

// Files that crashed, aborted or hung Assimp 5.2 (fuzz/regressions/mesh_ply/): one error naming the file instead.
TEST(MeshFiles, MalformedPlyHeadersAndFacesAreErrors) {
  const auto message = [](std::string_view bytes) { return read_error(bytes, MeshFormat::ply, "seg/tongue.ply"); };
  const std::string vertex = "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n";
  const std::string face = "element face 1\nproperty list uchar int vertex_indices\n";
  const std::string body = "0 0 0\n1 0 0\n0 1 0\n";
  EXPECT_EQ(message("ply\nformat ascii 1.0\n" + vertex + vertex + face + "end_header\n" + body + "3 0 1 2\n"),
            "seg/tongue.ply: not a readable ply mesh (PLY header line 7 declares the element 'vertex' twice)");
  EXPECT_EQ(message("ply\nformat ascii 1.0\nelement vertex 3\nproperty fl\xff\xff x\nend_header\n"),
            "seg/tongue.ply: not a readable ply mesh (PLY header line 4 holds bytes that are not text)");
  EXPECT_EQ(message("ply\nformat ascii 1.0\n" + vertex + face + "end_header\xff" + body),
            "seg/tongue.ply: not a readable ply mesh (no end_header line)");
  EXPECT_EQ(message("ply\nformat ascii 1.0\nelement vertex 99999\nend_header\n"),
            "seg/tongue.ply: not a readable ply mesh (PLY header line 3 is not 'element NAME COUNT' (a count up to the "
            "file size))");
  EXPECT_NE(message("ply\nformat ascii 1.0\n" + vertex + face + "end_header\n" + body + "3 0 1 7\n")
                .find("has the corner 7, not one of the 3 vertices"),
            std::string::npos);
  EXPECT_NE(message("ply\nformat ascii 1.0\n" + vertex + face + "end_header\n" + body + "0\n").find("point or line"),
            std::string::npos)
      << "a face of no corners";
  EXPECT_EQ(message("ply\nformat ascii 1.0\n" + vertex + face + "end_header\n" + body + "99999999 0 1 2\n"),
            "seg/tongue.ply: not a readable ply mesh (PLY line 13, element 'face' row 0, has the list count 99999999, "
            "more than its values)");
  std::string binary = "ply\nformat binary_little_endian 1.0\n" + vertex + face + "end_header\n";
  binary.append(36, '\0');                            // three vertices of three floats
  binary += std::string("\xff", 1) + "\x01\x02\x03";  // a list of 255 ints in 3 bytes
  EXPECT_EQ(message(binary),
            "seg/tongue.ply: not a readable ply mesh (PLY element 'face' row 0 has the list count 255, past the end "
            "of the file)");
  const std::string signed_face = "element face 1\nproperty list char int vertex_indices\n";
  std::string negative = "ply\nformat binary_little_endian 1.0\n" + vertex + signed_face + "end_header\n";
  negative.append(36, '\0');
  negative += std::string("\xa0", 1) + std::string(640, '\0');  // -96 as a char, 160 ints after it
  EXPECT_EQ(message(negative),
            "seg/tongue.ply: not a readable ply mesh (PLY element 'face' row 0 has the list count 160, negative as a "
            "char)");
}

// OBJ statements that made Assimp 5.2 read out of bounds (fuzz/regressions/mesh_obj/) are errors naming the line;
// a material library line is left out (Assimp would open the file it names).
TEST(MeshFiles, MalformedObjStatementsAreErrors) {
  const auto message = [](std::string_view bytes) { return read_error(bytes, MeshFormat::obj, "seg/tongue.obj"); };
  const std::string vertices = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  EXPECT_EQ(message(vertices + "f 1 2 4\n"),
            "seg/tongue.obj: not a readable obj mesh (OBJ line 4 has the corner '4', not an index of a vertex "
            "(texture coordinate, normal) given before)");
  EXPECT_NE(message(vertices + "f 1/1 2 3\n").find("has the corner '1/1'"), std::string::npos)
      << "no texture coordinates given";
  EXPECT_EQ(message("v 0 0 \x01\n"),
            "seg/tongue.obj: not a readable obj mesh (OBJ line 1 holds bytes that are not text)");
  EXPECT_EQ(message("v 0 0 nan\n"),
            "seg/tongue.obj: not a readable obj mesh (OBJ line 1 should give 3 to 6 finite numbers after 'v')");
  EXPECT_EQ(message("curv 0 1 1 2\n"),
            "seg/tongue.obj: not a readable obj mesh (OBJ line 1 is not a v, vn, vt, f, l, p, o, g, s, usemtl or "
            "mtllib statement ('curv'))");
  // Read without its material library: one triangle of vertices counted back from the last.
  EXPECT_EQ(message("mtllib /etc/passwd\r\n" + vertices + "vn 0 0 1\nf -3//1 -2//1 -1//1\n"), "no error");
}
}  // namespace
}  // namespace eti::geometry
