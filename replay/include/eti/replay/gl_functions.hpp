#pragma once
// The OpenGL 3.3 core functions the renderer uses, loaded at run time through the context back-end's
// GetProcAddress. Nothing links libGL or libOSMesa: either back-end may be missing on a machine (OSMesa was
// removed from Mesa 25.1), and linking both would make their same-named GL symbols collide.
#include <GL/gl.h>
#include <GL/glext.h>

namespace eti::render {

#define ETI_GL_FUNCTIONS(X)                                                              \
  X(const GLubyte*, GetString, (GLenum))                                                 \
  X(GLenum, GetError, ())                                                                \
  X(void, Viewport, (GLint, GLint, GLsizei, GLsizei))                                    \
  X(void, ClearColor, (GLfloat, GLfloat, GLfloat, GLfloat))                              \
  X(void, Clear, (GLbitfield))                                                           \
  X(void, Scissor, (GLint, GLint, GLsizei, GLsizei))                                     \
  X(void, ClearStencil, (GLint))                                                         \
  X(void, Enable, (GLenum))                                                              \
  X(void, Disable, (GLenum))                                                             \
  X(void, DepthFunc, (GLenum))                                                           \
  X(void, DepthMask, (GLboolean))                                                        \
  X(void, ColorMask, (GLboolean, GLboolean, GLboolean, GLboolean))                       \
  X(void, CullFace, (GLenum))                                                            \
  X(void, StencilFunc, (GLenum, GLint, GLuint))                                          \
  X(void, StencilOp, (GLenum, GLenum, GLenum))                                           \
  X(void, StencilOpSeparate, (GLenum, GLenum, GLenum, GLenum))                           \
  X(void, StencilMask, (GLuint))                                                         \
  X(void, PolygonOffset, (GLfloat, GLfloat))                                             \
  X(void, Finish, ())                                                                    \
  X(void, Flush, ())                                                                     \
  X(void, PixelStorei, (GLenum, GLint))                                                  \
  X(void, ReadPixels, (GLint, GLint, GLsizei, GLsizei, GLenum, GLenum, void*))           \
  X(void, GenFramebuffers, (GLsizei, GLuint*))                                           \
  X(void, DeleteFramebuffers, (GLsizei, const GLuint*))                                  \
  X(void, BindFramebuffer, (GLenum, GLuint))                                             \
  X(void, FramebufferRenderbuffer, (GLenum, GLenum, GLenum, GLuint))                     \
  X(GLenum, CheckFramebufferStatus, (GLenum))                                            \
  X(void, GenRenderbuffers, (GLsizei, GLuint*))                                          \
  X(void, DeleteRenderbuffers, (GLsizei, const GLuint*))                                 \
  X(void, BindRenderbuffer, (GLenum, GLuint))                                            \
  X(void, RenderbufferStorage, (GLenum, GLenum, GLsizei, GLsizei))                       \
  X(GLuint, CreateShader, (GLenum))                                                      \
  X(void, DeleteShader, (GLuint))                                                        \
  X(void, ShaderSource, (GLuint, GLsizei, const GLchar* const*, const GLint*))           \
  X(void, CompileShader, (GLuint))                                                       \
  X(void, GetShaderiv, (GLuint, GLenum, GLint*))                                         \
  X(void, GetShaderInfoLog, (GLuint, GLsizei, GLsizei*, GLchar*))                        \
  X(GLuint, CreateProgram, ())                                                           \
  X(void, DeleteProgram, (GLuint))                                                       \
  X(void, AttachShader, (GLuint, GLuint))                                                \
  X(void, LinkProgram, (GLuint))                                                         \
  X(void, GetProgramiv, (GLuint, GLenum, GLint*))                                        \
  X(void, GetProgramInfoLog, (GLuint, GLsizei, GLsizei*, GLchar*))                       \
  X(void, UseProgram, (GLuint))                                                          \
  X(GLint, GetUniformLocation, (GLuint, const GLchar*))                                  \
  X(void, Uniform1f, (GLint, GLfloat))                                                   \
  X(void, Uniform1i, (GLint, GLint))                                                     \
  X(void, Uniform2f, (GLint, GLfloat, GLfloat))                                          \
  X(void, Uniform3fv, (GLint, GLsizei, const GLfloat*))                                  \
  X(void, Uniform4fv, (GLint, GLsizei, const GLfloat*))                                  \
  X(void, UniformMatrix3fv, (GLint, GLsizei, GLboolean, const GLfloat*))                 \
  X(void, UniformMatrix4fv, (GLint, GLsizei, GLboolean, const GLfloat*))                 \
  X(void, GenVertexArrays, (GLsizei, GLuint*))                                           \
  X(void, DeleteVertexArrays, (GLsizei, const GLuint*))                                  \
  X(void, BindVertexArray, (GLuint))                                                     \
  X(void, GenBuffers, (GLsizei, GLuint*))                                                \
  X(void, DeleteBuffers, (GLsizei, const GLuint*))                                       \
  X(void, BindBuffer, (GLenum, GLuint))                                                  \
  X(void, BufferData, (GLenum, GLsizeiptr, const void*, GLenum))                         \
  X(void, VertexAttribPointer, (GLuint, GLint, GLenum, GLboolean, GLsizei, const void*)) \
  X(void, EnableVertexAttribArray, (GLuint))                                             \
  X(void, DrawElements, (GLenum, GLsizei, GLenum, const void*))                          \
  X(void, DrawArrays, (GLenum, GLint, GLsizei))

/// One pointer per GL function, named without the "gl" prefix: gl.Clear(GL_COLOR_BUFFER_BIT).
struct GlFunctions {
#define ETI_GL_DECLARE(ret, name, args) ret(*name) args = nullptr;
  ETI_GL_FUNCTIONS(ETI_GL_DECLARE)
#undef ETI_GL_DECLARE
};

/// Fills the table with `get_proc("glName")`; throws eti::Error naming the first function it cannot find.
using GetProcAddress = void* (*)(const char* name, void* user);
GlFunctions load_gl_functions(GetProcAddress get_proc, void* user);
}  // namespace eti::render
