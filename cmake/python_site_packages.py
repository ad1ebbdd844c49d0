"""Prints where this interpreter looks for modules installed under a prefix, relative to the prefix.

   python3 python_site_packages.py PREFIX

The folder is, in order: the user site-packages when PREFIX is the user base (~/.local, or
$PYTHONUSERBASE); a site- or dist-packages folder on this interpreter's sys.path under PREFIX (Debian's
/usr/local/lib/python3.X/dist-packages for /usr/local); else the prefix scheme's platlib
(PREFIX/lib/python3.X/site-packages, a virtual environment's layout).
"""
import os
import site
import sys
import sysconfig


def real(path):
    return os.path.realpath(os.path.expanduser(path))


def under(path, prefix):
    return os.path.commonpath([path, prefix]) == prefix


def main():
    prefix = real(sys.argv[1])
    if site.ENABLE_USER_SITE is not False and real(site.getuserbase()) == prefix:
        return os.path.relpath(real(site.getusersitepackages()), prefix)
    on_path = []
    for entry in sys.path:
        if not entry or os.path.basename(entry) not in ("site-packages", "dist-packages"):
            continue
        entry = real(entry)
        if under(entry, prefix):
            on_path.append(os.path.relpath(entry, prefix))
    # Under /usr, /usr/local/lib/... is on the path too: the prefix's own lib folder comes first.
    on_path.sort(key=lambda rel: (not rel.startswith("lib"), len(rel)))
    if on_path:
        return on_path[0]
    scheme = "posix_prefix" if "posix_prefix" in sysconfig.get_scheme_names() else None
    platlib = sysconfig.get_path("platlib", scheme, vars={"base": prefix, "platbase": prefix})
    return os.path.relpath(real(platlib), prefix)


if __name__ == "__main__":
    print(main())
