# Bash completion for skinbank: the commands; each command's options as its --help lists them; the
# values of an option that has a fixed set (as --help shows them, a|b|c or {a,b,c}); subject ids of
# the bank on the line after --skin, --shape, --subject(s), --center, --frame and as the ids of
# info, remove and rename (a comma-separated list completes its last item); files everywhere else.
_skinbank_subjects() {
  local exe=$1 bank=$2 cur=$3 head= last=$3
  if [[ $cur == *,* ]]; then
    head=${cur%,*},
    last=${cur##*,}
  fi
  local ids
  ids=$("$exe" list "$bank" 2>/dev/null | awk 'NR > 1 {print $1}')
  COMPREPLY=($(compgen -P "$head" -W "$ids" -- "$last"))
}

_skinbank() {
  local cur=${COMP_WORDS[COMP_CWORD]} prev=${COMP_WORDS[COMP_CWORD - 1]} exe=${COMP_WORDS[0]}
  if ((COMP_CWORD == 1)); then
    local commands
    commands=$("$exe" --help 2>/dev/null | awk '/^Subcommands:/ {on = 1; next} on && NF {print $1}')
    COMPREPLY=($(compgen -W "$commands --help --version" -- "$cur"))
    return
  fi
  local cmd=${COMP_WORDS[1]} bank= word
  for word in "${COMP_WORDS[@]:2:COMP_CWORD-2}"; do
    if [[ $word == *.h5 && -f $word ]]; then
      bank=$word
      break
    fi
  done
  case $prev in
    --skin | --shape | --subject | --subjects | --center | --frame)
      if [[ -n $bank ]]; then
        _skinbank_subjects "$exe" "$bank" "$cur"
        return
      fi
      ;;
  esac
  if [[ $prev == --* ]]; then
    local values
    values=$("$exe" "$cmd" --help 2>/dev/null | awk -v flag="$prev" '{
      for (i = 1; i < NF; ++i) {
        n = split($i, names, ",")
        for (k = 1; k <= n; ++k)
          if (names[k] == flag && ($(i + 1) ~ /\|/ || $(i + 1) ~ /\{.*\}/)) {
            v = $(i + 1); sub(/^[A-Z]*:/, "", v); gsub(/[{}]/, "", v); gsub(/[|,]/, " ", v); print v
          }
      }
    }')
    if [[ -n $values ]]; then
      COMPREPLY=($(compgen -W "$values" -- "$cur"))
      return
    fi
  fi
  if [[ $cur == -* ]]; then
    local options
    options=$("$exe" "$cmd" --help 2>/dev/null | grep -oE -- '--[a-z][a-z0-9-]*' | sort -u)
    COMPREPLY=($(compgen -W "$options" -- "$cur"))
    return
  fi
  case $cmd in
    info | remove | rename)
      if [[ -n $bank && $prev != -* && $prev != "$cmd" ]]; then
        _skinbank_subjects "$exe" "$bank" "$cur"
        return
      fi
      ;;
  esac
  COMPREPLY=()
}
complete -o default -F _skinbank skinbank
