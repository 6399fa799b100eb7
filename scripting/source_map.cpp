#include "scripting/source_map.hpp"

#include <cctype>
#include <vector>

namespace taut {

namespace {

struct Token {
  enum Kind { Name, String, Number, Symbol } kind;
  std::string text;
  int line;
};

// length of a long bracket opening "[==[" at s[i], or 0
size_t long_bracket(const std::string& s, size_t i, int& level) {
  if (s[i] != '[') return 0;
  size_t j = i + 1;
  level = 0;
  while (j < s.size() && s[j] == '=') ++level, ++j;
  return (j < s.size() && s[j] == '[') ? j - i + 1 : 0;
}

std::vector<Token> tokenize(const std::string& s) {
  std::vector<Token> out;
  int line = 1;
  size_t i = 0;
  auto skip_long = [&](size_t from, int level) {
    std::string close(size_t(level) + 2, '=');  // "]==]" (built in place: GCC 12 warns falsely on "]" + s)
    close.front() = close.back() = ']';
    size_t end = s.find(close, from);
    end = end == std::string::npos ? s.size() : end + close.size();
    for (size_t k = from; k < end; ++k) line += s[k] == '\n';
    return end;
  };
  while (i < s.size()) {
    const char c = s[i];
    if (c == '\n') { ++line; ++i; continue; }
    if (std::isspace(static_cast<unsigned char>(c))) { ++i; continue; }
    if (c == '-' && i + 1 < s.size() && s[i + 1] == '-') {
      int level;
      if (i + 2 < s.size()) {
        if (size_t n = long_bracket(s, i + 2, level)) { i = skip_long(i + 2 + n, level); continue; }
      }
      while (i < s.size() && s[i] != '\n') ++i;
      continue;
    }
    int level;
    if (size_t n = long_bracket(s, i, level)) {
      const int l0 = line;
      i = skip_long(i + n, level);
      out.push_back({Token::String, "", l0});
      continue;
    }
    if (c == '"' || c == '\'') {
      const int l0 = line;
      std::string text;
      ++i;
      while (i < s.size() && s[i] != c) {
        if (s[i] == '\\' && i + 1 < s.size()) { line += s[i + 1] == '\n'; text += s[i + 1]; i += 2; continue; }
        if (s[i] == '\n') break;  // unfinished string: Lua reports it
        text += s[i++];
      }
      ++i;
      out.push_back({Token::String, text, l0});
      continue;
    }
    if (std::isalpha(static_cast<unsigned char>(c)) || c == '_') {
      size_t j = i;
      while (j < s.size() && (std::isalnum(static_cast<unsigned char>(s[j])) || s[j] == '_')) ++j;
      out.push_back({Token::Name, s.substr(i, j - i), line});
      i = j;
      continue;
    }
    if (std::isdigit(static_cast<unsigned char>(c)) || (c == '.' && i + 1 < s.size() && std::isdigit(static_cast<unsigned char>(s[i + 1])))) {
      size_t j = i;
      while (j < s.size() && (std::isalnum(static_cast<unsigned char>(s[j])) || s[j] == '.' ||
                              ((s[j] == '+' || s[j] == '-') && (s[j - 1] == 'e' || s[j - 1] == 'E' || s[j - 1] == 'p' || s[j - 1] == 'P'))))
        ++j;
      out.push_back({Token::Number, s.substr(i, j - i), line});
      i = j;
      continue;
    }
    // two-character symbols that matter: '==' must not read as '=' (a key)
    if (i + 1 < s.size()) {
      const std::string two = s.substr(i, 2);
      if (two == "==" || two == "~=" || two == "<=" || two == ">=" || two == "::" || two == "//" || two == "..") {
        out.push_back({Token::Symbol, two, line});
        i += 2;
        continue;
      }
    }
    out.push_back({Token::Symbol, std::string(1, c), line});
    ++i;
  }
  return out;
}

bool opens_block(const Token& t) {
  return t.kind == Token::Name && (t.text == "function" || t.text == "if" || t.text == "do" || t.text == "repeat");
}
bool closes_block(const Token& t) {
  return t.kind == Token::Name && (t.text == "end" || t.text == "until");
}
bool is_sym(const Token& t, const char* s) { return t.kind == Token::Symbol && t.text == s; }

class Parser {
 public:
  Parser(const std::vector<Token>& t, std::map<std::string, int>& lines) : t_(t), lines_(lines) {}

  // t_[p] is '{'; returns the index after the matching '}'
  size_t table(size_t p, const std::string& path) {
    ++p;
    int index = 0;
    while (p < t_.size() && !is_sym(t_[p], "}")) {
      std::string key;
      int line = t_[p].line;
      if (t_[p].kind == Token::Name && p + 1 < t_.size() && is_sym(t_[p + 1], "=")) {
        key = '.';
        key += t_[p].text;
        p += 2;
      } else if (is_sym(t_[p], "[")) {
        // [expr] = value: a string literal key is named, others are not mapped
        const size_t close = skip(p + 1, "]");
        if (close == p + 2 && t_[p + 1].kind == Token::String) {
          key = '.';
          key += t_[p + 1].text;
        }
        p = close + 1;
        if (p < t_.size() && is_sym(t_[p], "=")) ++p;
      } else {
        key = '[';
        key += std::to_string(++index);
        key += ']';
      }
      const std::string sub = key.empty() ? std::string() : (path.empty() && key[0] == '.' ? key.substr(1) : path + key);
      if (!sub.empty()) lines_.emplace(sub, line);
      if (p < t_.size() && is_sym(t_[p], "{") && !sub.empty()) p = table(p, sub);
      p = skip(p, nullptr);
      if (p < t_.size() && (is_sym(t_[p], ",") || is_sym(t_[p], ";"))) ++p;
    }
    return p + 1;
  }

  // advances to the next ',', ';' or '}' (or `stop`) at nesting depth 0
  size_t skip(size_t p, const char* stop) {
    int depth = 0;
    for (; p < t_.size(); ++p) {
      const Token& k = t_[p];
      if (depth == 0) {
        if (stop && is_sym(k, stop)) return p;
        if (!stop && (is_sym(k, ",") || is_sym(k, ";") || is_sym(k, "}"))) return p;
      }
      if (is_sym(k, "{") || is_sym(k, "(") || is_sym(k, "[") || opens_block(k)) ++depth;
      if (is_sym(k, "}") || is_sym(k, ")") || is_sym(k, "]") || closes_block(k)) --depth;
      if (depth < 0) return p;
    }
    return p;
  }

 private:
  const std::vector<Token>& t_;
  std::map<std::string, int>& lines_;
};

}  // namespace

SourceMap::SourceMap(const std::string& source) {
  const std::vector<Token> t = tokenize(source);
  // the chunk's last `return` outside any function or block
  int depth = 0;
  size_t ret = t.size();
  for (size_t i = 0; i < t.size(); ++i) {
    if (opens_block(t[i])) ++depth;
    else if (closes_block(t[i])) --depth;
    else if (depth == 0 && t[i].kind == Token::Name && t[i].text == "return") ret = i;
  }
  if (ret == t.size()) return;
  return_line_ = t[ret].line;
  if (ret + 1 < t.size() && is_sym(t[ret + 1], "{")) {
    Parser p(t, lines_);
    p.table(ret + 1, "");
  }
}

int SourceMap::line(const std::string& path) const {
  std::string p = path;
  while (!p.empty()) {
    if (auto it = lines_.find(p); it != lines_.end()) return it->second;
    const size_t cut = p.find_last_of(".[");
    if (cut == std::string::npos || cut == 0) break;
    p = p.substr(0, cut);
  }
  if (auto it = lines_.find(p); it != lines_.end()) return it->second;
  return return_line_;
}

}  // namespace taut
