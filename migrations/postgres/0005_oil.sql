-- A pump type's oil (issue 13): the grade and viscosity index, or two datasheet viscosities, and
-- the temperature its pumps' leakage is normalised to, as the API took them (`OilSpec`, JSON).
-- NULL: no oil known, leakage is reported as measured.
ALTER TABLE pump_types ADD COLUMN oil_json TEXT CHECK (oil_json IS NULL OR pw_json_valid(oil_json));
