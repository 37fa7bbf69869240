#include "xdmf.hpp"

#include <plexus/io/run_index.hpp>
#include <plexus/io/files.hpp>

#include <cstdio>

namespace plexus::io {

namespace xdmf {

std::string number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", value);
  return text;
}

std::string dims_text(const std::vector<std::size_t>& dims) {
  std::string text;
  for (std::size_t d : dims) {
    if (!text.empty()) text += ' ';
    text += std::to_string(d);
  }
  return text;
}

std::string data_item(const StoredArray& a, const std::string& indent) {
  const char* type = a.type == NumberType::Float ? "Float" : a.type == NumberType::Int ? "Int" : "UChar";
  return indent + "<DataItem Dimensions=\"" + dims_text(a.dims) + "\" NumberType=\"" + type +
         "\" Precision=\"" + std::to_string(a.precision) + "\" Format=\"HDF\">" + a.file + ":" +
         a.dataset + "</DataItem>\n";
}

std::string attributes(const std::vector<NodeAttribute>& list, const std::string& indent) {
  std::string text;
  for (const NodeAttribute& a : list) {
    text += indent + "<Attribute Name=\"" + a.name + "\" AttributeType=\"" +
            (a.components == 3 ? "Vector" : "Scalar") + "\" Center=\"Node\">\n" +
            data_item(a.array, indent + "  ") + indent + "</Attribute>\n";
  }
  return text;
}

std::string temporal_collection_document(const std::string& name, const std::string& grids) {
  return "<?xml version=\"1.0\" ?>\n"
         "<Xdmf Version=\"2.0\">\n"
         "  <Domain>\n"
         "    <Grid Name=\"" + name + "\" GridType=\"Collection\" CollectionType=\"Temporal\">\n" +
         grids +
         "    </Grid>\n"
         "  </Domain>\n"
         "</Xdmf>\n";
}

}  // namespace xdmf

void write_run_index(const std::filesystem::path& run_dir, const std::vector<std::string>& series) {
  std::string includes;
  for (const std::string& file : series) {
    includes += "    <xi:include href=\"" + file + "\" xpointer=\"xpointer(//Xdmf/Domain/Grid)\"/>\n";
  }
  write_file_atomically(run_dir / "run.xdmf",
                        "<?xml version=\"1.0\" ?>\n"
                        "<Xdmf Version=\"2.0\" xmlns:xi=\"http://www.w3.org/2001/XInclude\">\n"
                        "  <Domain>\n" + includes +
                        "  </Domain>\n"
                        "</Xdmf>\n");
}

}  // namespace plexus::io
